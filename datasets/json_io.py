"""One safe JSON reader for every JSON file the project reads (LabelMe files, meta.json, model cards).

``json.loads`` does not only raise ``JSONDecodeError``: a deeply nested document (``[[[[...]]]]``) raises
``RecursionError``, an integer literal of more than 4300 digits raises a plain ``ValueError``, an undecodable
byte raises ``UnicodeDecodeError``, a folder named ``x.json`` raises ``IsADirectoryError``. ``read_json`` turns
each of these into one ``DataError`` that names the file and says what to do, so a batch job can report the
file and go on with the others.
"""

from __future__ import annotations

import json
from pathlib import Path

from datasets.errors import DataError


def read_json(path: str | Path, what: str = "JSON file", fix: str = "fix or re-create it"):
    """The parsed document of ``path``; any failure to read or parse it is a ``DataError`` naming the file.

    ``what`` names the file in messages (e.g. "LabelMe file", "model card"), ``fix`` says what to do."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataError(f"{path}: {what} not found; check the path") from None
    except IsADirectoryError:
        raise DataError(f"{path}: {what} is a folder, not a file; {fix}") from None
    except UnicodeDecodeError as e:
        raise DataError(f"{path}: {what} is not UTF-8 text ({e.reason} at byte {e.start}); {fix}") from None
    except OSError as e:
        raise DataError(f"{path}: cannot read the {what} ({e.strerror or e}); {fix}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise DataError(
            f"{path}: malformed JSON (line {e.lineno}, column {e.colno}: {e.msg}) in the {what}; {fix}"
        ) from None
    except RecursionError:
        raise DataError(f"{path}: the {what} is nested too deeply to be read (a JSON bomb?); {fix}") from None
    except (ValueError, MemoryError) as e:  # e.g. an integer literal over Python's 4300-digit limit
        raise DataError(f"{path}: the {what} cannot be parsed ({type(e).__name__}: {str(e)[:120]}); {fix}") from None
