"""Where the bundled catalogs and case-study files are.

In the repository they live in the top-level ``data/`` folder, which pyproject.toml installs as
the package ``milpdesign.data`` (wheel and editable installs alike), found here through
``importlib.resources``. A source tree put on ``sys.path`` without being installed has no such
package; then the repository's ``data/`` folder is used directly.
"""
from __future__ import annotations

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
