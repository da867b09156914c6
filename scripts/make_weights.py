"""``make weights``: rebuild the shipped default models in ``weights/`` (fresh data, the three CPU recipes, export).

    python scripts/make_weights.py [--seed 12] [--n-scenes 3000] [--fp16 auto|always|never] [--dry-run]

Hours of CPU (the recipes: 20 + 45 + 70 + 70 minutes of training, plus data and test passes); resumable. See
``training/weights.py``.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from training.weights import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
