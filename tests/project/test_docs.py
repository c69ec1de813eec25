"""The documentation is true: every code block of README.md and docs/ runs verbatim, and the site
builds with ``mkdocs build --strict``.

Each page runs in a fresh folder with an empty results store (the default ``./.cache/milpdesign``),
its blocks in order, as a new user would type them: ``python`` blocks as a plain script (no main
guard), ``bash`` blocks with ``bash -euo pipefail``, and a ``toml`` block preceded by
``<!-- file: NAME -->`` written to NAME first. ``text`` blocks are displays (command synopses,
diagrams). A ``bash`` or ``python`` block preceded by ``<!-- not run: REASON -->`` is skipped,
with its reason: only the set-up commands, which install the project (CI runs the test command
itself).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"(?:<!--\s*(?P<marker>not run|file):\s*(?P<arg>[^>]*?)\s*-->\s*\n)?"
                   r"^```(?P<lang>[\w-]*)[^\n]*\n(?P<body>.*?)^```\s*$", re.M | re.S)
RUNNABLE = {"python", "bash"}
KNOWN = RUNNABLE | {"toml", "text", "json"}


def blocks(page: Path) -> list[dict]:
    return [m.groupdict() for m in FENCE.finditer(page.read_text())]


def _env(folder: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MILPDESIGN_", "PYTEST"))}
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["HOME"] = str(folder)
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_code_block_runs_verbatim(page, tmp_path):
    env = _env(tmp_path)
    ran = 0
    for i, block in enumerate(blocks(page)):
        lang, body, marker = block["lang"], block["body"], block["marker"]
        assert lang in KNOWN, f"{page.name} block {i}: say the block's language ({sorted(KNOWN)})"
        if marker == "not run":
            assert lang in RUNNABLE and block["arg"], f"{page.name} block {i}: 'not run' needs a reason"
            continue
        if marker == "file":
            (tmp_path / block["arg"]).write_text(body)
            continue
        if lang == "python":
            script = tmp_path / f"block_{i}.py"
            script.write_text(body)
            argv = [sys.executable, script.name]
        elif lang == "bash":
            argv = ["bash", "-euo", "pipefail", "-c", body]
        else:
            continue
        proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (f"{page.name} block {i} ({lang}) failed:\n{body}\n"
                                      f"--- stderr:\n{proc.stderr[-3000:]}")
        assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
        ran += 1
    if page.name in ("README.md", "quickstart.md", "studies.md", "catalogs.md", "cli.md", "api.md"):
        assert ran, f"{page.name}: no block ran"


def test_the_complete_minimal_study_of_the_docs_is_a_study_file(tmp_path):
    from milpdesign.model.catalog import load_catalog
    from milpdesign.model.study import load_study
    (block,) = [b for b in blocks(ROOT / "docs" / "studies.md") if b["marker"] == "file"]
    path = tmp_path / block["arg"]
    path.write_text(block["body"])
    study = load_study(path)
    assert study.name == "my_study" and len(study.fleets(load_catalog())) > 0 and study.tasks


def test_mkdocs_build_is_strict_and_silent(tmp_path):
    mkdocs = Path(sys.executable).with_name("mkdocs")
    if not mkdocs.exists():
        pytest.skip("mkdocs is not installed (the [docs] extra)")
    proc = subprocess.run([str(mkdocs), "build", "--strict", "--site-dir", str(tmp_path / "site")], cwd=ROOT,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert proc.returncode == 0, proc.stderr
    assert "WARNING" not in proc.stderr, proc.stderr
    assert (tmp_path / "site" / "api" / "index.html").read_text().count("maximize") >= 1
