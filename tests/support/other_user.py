"""Running this project's Python as another user (``nobody`` through setpriv when the tests run as
root), for the tests of read-only folders and installs."""
from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def interpreter_as(prefix: list[str], cwd: Path) -> list[str]:
    """A command line running this project's Python as the other user, or skip saying why not."""
    path = os.pathsep.join([str(REPO), *site.getsitepackages()])
    versioned = shutil.which(f"python{sys.version_info.major}.{sys.version_info.minor}", path="/usr/bin:/usr/local/bin")
    why = "no interpreter"
    for python in dict.fromkeys(filter(None, [sys.executable, versioned])):  # the venv's may live in /root
        argv = [*prefix, "env", f"PYTHONPATH={path}", "HOME=/nonexistent", python]
        probe = subprocess.run([*argv, "-c", "import milpdesign.cli"], cwd=cwd, capture_output=True, text=True,
                               timeout=120, check=False)
        if probe.returncode == 0:
            return argv
        why = (probe.stderr.strip().splitlines() or [f"exit {probe.returncode}"])[-1]
    pytest.skip(f"cannot run this project's Python as another user here: {why}")
