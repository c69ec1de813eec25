"""The layer contracts of pyproject.toml hold, they catch a violation, and no import cycle exists.

The contracts (import-linter) say which layer may import which; the cycle check covers what they
cannot: modules of one layer importing each other in a circle, including imports made inside
functions (grimp sees those too).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import networkx as nx

ROOT = Path(__file__).resolve().parents[2]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT_IMPORTS), "--config", str(root / "pyproject.toml"), "--no-cache"],
                          cwd=root, capture_output=True, text=True, env={"PYTHONPATH": str(root), "PATH": ""})


def test_layer_contracts_are_kept():
    proc = lint_imports(ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout


def test_a_model_module_importing_the_report_layer_breaks_the_contract(tmp_path):
    for name in ("milpdesign", "simulation"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    catalog = tmp_path / "milpdesign" / "model" / "catalog.py"
    catalog.write_text(catalog.read_text() + "\nfrom milpdesign.report.figures import plt  # a layer violation\n")
    proc = lint_imports(tmp_path)
    assert proc.returncode == 1
    assert "milpdesign.model is not allowed to import milpdesign.report" in proc.stdout


def test_no_import_cycle_among_the_repository_modules():
    # imports made only for type annotations (``if TYPE_CHECKING:``) never run, so they close no cycle
    graph = grimp.build_graph("milpdesign", "simulation", include_external_packages=False,
                              exclude_type_checking_imports=True)
    edges = nx.DiGraph()
    for module in graph.modules:
        for imported in graph.find_modules_directly_imported_by(module):
            edges.add_edge(module, imported)
    cycles = [sorted(c) for c in nx.strongly_connected_components(edges) if len(c) > 1]
    assert cycles == []
