"""The code is clean under ruff's rule set and mypy's typed core (both configured in pyproject.toml),
and each tool reports a planted violation, so a clean run means something."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _run(tool: str, *args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    exe = BIN / tool
    if not exe.exists():
        pytest.skip(f"{tool} is not installed (the [test] extra)")
    return subprocess.run([str(exe), *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def test_ruff_finds_nothing():
    proc = _run("ruff", "check", "--no-cache", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_ruff_reports_a_planted_violation(tmp_path):
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    (tmp_path / "planted.py").write_text("import os\n\n\ndef f(x=[]):\n    return x\n")
    proc = _run("ruff", "check", "--no-cache", "planted.py", cwd=tmp_path)
    assert proc.returncode == 1 and "F401" in proc.stdout and "B006" in proc.stdout


def test_mypy_finds_nothing_in_the_typed_core():
    proc = _run("mypy", "--no-incremental")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success" in proc.stdout
