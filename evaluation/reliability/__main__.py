"""``python -m evaluation.reliability [parts=1,2,3,4,5] [planner_problems=10000] [datagen_kills=20] ...``

The reliability suite (``make reliability``): corrupt and hostile inputs for every reader (1), generation killed
at random points (2), the planner on random problems (3), training killed and resumed (4), the episode loop's
fault injection (5, once it exists). Prints one table and writes it as Markdown to
``outputs/reports/reliability/<time>/report.md`` (plus ``details.json``). Exit status 1 when a part has a crash
or a lost / modified good item.
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

DEFAULTS = {
    "parts": "1,2,3,4,5",
    "planner_problems": 10_000,
    "planner_workers": 2,  # processes for part 3 (the problems do not depend on it)
    "datagen_scenes": 40,
    "datagen_kills": 20,
    "train_epochs": 3,
    "fuzz_examples": 1000,
    "episodes": 2,  # part 5: episodes of python -m inference faults=all10
    "out": "outputs/reports/reliability",
    "seed": 0,
    "keep": False,  # keep the work folder (corpus, generated sets, runs) for inspection
}


def parse(argv: list[str]) -> dict:
    args = dict(DEFAULTS)
    for a in argv:
        if "=" not in a:
            raise SystemExit(f"error: arguments are key=value, got {a!r}; keys: {', '.join(DEFAULTS)}")
        k, v = a.split("=", 1)
        if k not in DEFAULTS:
            raise SystemExit(f"error: unknown key {k!r}; keys: {', '.join(DEFAULTS)}")
        d = DEFAULTS[k]
        args[k] = (v.lower() in ("1", "true", "yes")) if isinstance(d, bool) else type(d)(v)
    return args


def main(argv: list[str]) -> int:
    from evaluation.reliability.suite import run_suite

    return run_suite(parse(argv))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
