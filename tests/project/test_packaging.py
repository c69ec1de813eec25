"""Packaging: every package folder is installed, optional backends fail with one line, and (slow)
a built wheel works from outside the checkout with its bundled catalogs and studies."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from simulation import speed_profile
from simulation.optional import MissingBackendError, require

ROOT = Path(__file__).resolve().parents[2]
SMALL = """
name = "tiny"
planners = ["MRTA"]
[[maps]]
name = "S"
width_m = 40
height_m = 60
[fleet]
types = ["ground"]
max_per_type = { ground = 2 }
[[tasks]]
name = "cover"
requirements = [{ map = "S", coverage = 0.9 }]
[simulation]
cell_m = 4.0
"""


def test_every_source_package_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapped = {name: ROOT / folder for name, folder in config["package-dir"].items()}
    found = {".".join(p.parent.relative_to(ROOT).parts) for top in ("milpdesign", "simulation")
             for p in (ROOT / top).rglob("__init__.py")}

    def folder(package: str) -> Path:
        top = next((m for m in mapped if package == m or package.startswith(m + ".")), None)
        rest = package[len(top):].lstrip(".").split(".") if top else package.split(".")
        return (mapped[top] if top else ROOT).joinpath(*filter(None, rest))

    data_only = {p for p in config["packages"] if folder(p).is_dir() and not any(folder(p).glob("*.py"))}
    assert set(config["packages"]) == found | set(mapped) | data_only
    assert all((folder / "__init__.py").is_file() for folder in mapped.values())


def test_missing_optional_backend_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi now raises ModuleNotFoundError
    with pytest.raises(MissingBackendError) as info:
        speed_profile.max_speed_sq_profile([1.0], [1.0, 1.0], 1.0, backend="casadi")
    assert str(info.value) == ("casadi is not installed: it is an optional backend; install it with: "
                               "pip install 'milpdesign[crosscheck]'")
    assert require("math", "crosscheck").pi > 3


def test_cli_scheduler_without_dask_exits_2(monkeypatch, tmp_path, capsys):
    from milpdesign.cli import main
    monkeypatch.setitem(sys.modules, "distributed", None)
    study = tmp_path / "tiny.toml"
    study.write_text(SMALL)
    assert main(["simulate", str(study), "--cache", str(tmp_path), "--scheduler", "tcp://127.0.0.1:1", "-q"]) == 2
    assert capsys.readouterr().err == ("error: distributed is not installed: it is an optional backend; "
                                       "install it with: pip install 'milpdesign[dask]'\n")


@pytest.mark.slow
def test_wheel_works_outside_the_checkout(tmp_path):
    """Build the wheel, unpack it into a folder (dependencies come from this environment), and run
    it from a folder outside the checkout: version, catalog, and load_study -> simulate -> solve."""
    source = tmp_path / "source"  # a copy: setuptools writes build/ and *.egg-info next to the sources
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source)
    for name in ("milpdesign", "simulation", "data"):
        shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"), str(source)],
                   check=True, capture_output=True)
    wheel = next((tmp_path / "dist").glob("milpdesign-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for name in ("catalogs/battery.csv", "catalogs/actuation.csv", "catalogs/sensing.csv",
                 *(f"studies/cs{i}.toml" for i in range(1, 5)), "studies/quick.toml", "studies/harbour.geojson"):
        assert f"milpdesign/data/{name}" in names
    assert "milpdesign/report/assets/explore.html" in names
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    work = tmp_path / "work"
    work.mkdir()
    (work / "tiny.toml").write_text(SMALL)
    env = {"PYTHONPATH": str(site), "PATH": ""}

    def run(*args):
        return subprocess.run([sys.executable, *args], cwd=work, env=env, capture_output=True, text=True,
                              check=True).stdout

    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert run("-m", "milpdesign", "--version").strip() == f"milpdesign {version}"
    assert "NiCad" in run("-m", "milpdesign", "catalog")
    out = run("-c", "import milpdesign as md\n"
                    "s = md.load_study('tiny.toml'); md.simulate(s, workers=1, progress=False)\n"
                    "print(md.__file__); print(md.load_study('cs1').path)\n"
                    "print(md.solve(s).fronts['cover'].to_frame()[['n_ground', 'time_s']].to_json(orient='values'))")
    module, cs1, front = out.splitlines()
    assert module.startswith(str(site)) and cs1.startswith(str(site))
    assert (work / ".cache" / "milpdesign" / "results.sqlite").is_file()
    rows = json.loads(front)
    assert rows and all(n in (1, 2) and t > 0 for n, t in rows)
