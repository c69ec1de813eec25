"""Where the bundled catalogs and case-study files are.

In the repository they live in the top-level ``data/`` folder, which pyproject.toml installs as
the package ``milpdesign.data`` (wheel and editable installs alike), found here through
``importlib.resources``. A source tree put on ``sys.path`` without being installed has no such
package; then the repository's ``data/`` folder is used directly.
"""
from __future__ import annotations

import difflib
from importlib.resources import files
from pathlib import Path


def data_dir() -> Path:
    """The folder holding ``catalogs/`` and ``studies/``."""
    try:
        root = files("milpdesign.data")
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[2] / "data"
    # pip installs wheels unpacked, so the resource root is a real folder (the catalog and study
    # loaders take paths, as they also read user folders).
    return Path(str(root))


CATALOG_DIR = data_dir() / "catalogs"
STUDY_DIR = data_dir() / "studies"


def study_names() -> list[str]:
    """The bundled studies' names (``cs1``, ``quick``, ...), sorted."""
    return sorted(p.stem for p in STUDY_DIR.glob("*.toml"))


def study_not_found(name: str) -> str:
    """Why ``name`` opens no study: not found, then, for a name without a folder, the bundled names
    most like it (difflib's ratio >= 0.6 ignoring case, at most three, best first), then every one."""
    names, stem = study_names(), Path(name).stem.lower()
    close = sorted(difflib.get_close_matches(stem, names, n=3) if Path(name).name == name else [],
                   key=lambda n: (-difflib.SequenceMatcher(None, stem, n).ratio(), n))
    guess = f"; did you mean {' or '.join(close)}?" if close else ""
    return f"study file not found{guess} (give a path or one of: {', '.join(names)})"
