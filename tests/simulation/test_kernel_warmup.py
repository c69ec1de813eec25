"""The kernels' compile cache and warm-up: the cache goes to the user's folder unless
``NUMBA_CACHE_DIR`` says otherwise (so a read-only install compiles and simulates), the warm-up's
table of entry kernels matches the kernels (names, arities) and the signatures runs of every
planner call, and a warm-up compiles each kernel once, then only checks its stamps."""
from __future__ import annotations

import inspect
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from simulation.kernels import warmup
from simulation.planners import PLANNER_MODULES

REPO = Path(__file__).resolve().parents[2]


def _python(code: str, env: dict, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True, text=True,
                          timeout=600, check=False)


def _env(**overrides) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env["PYTHONPATH"] = str(REPO)
    env.update(overrides)
    return env


PRINT_CACHE_DIR = "import simulation.kernels, numba; print(numba.config.CACHE_DIR)"


def test_cache_defaults_to_the_user_cache_folder(tmp_path):
    done = _python(PRINT_CACHE_DIR, _env(XDG_CACHE_HOME=str(tmp_path)))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(tmp_path / "milpdesign" / "numba")


def test_numba_cache_dir_is_honoured(tmp_path):
    done = _python(PRINT_CACHE_DIR, _env(XDG_CACHE_HOME=str(tmp_path / "unused"), NUMBA_CACHE_DIR=str(tmp_path)))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(tmp_path)


def test_read_only_package_compiles_into_the_user_folder():
    """The package copied into a folder its user cannot write, run by a user whose only writable
    folder is its cache folder (``NUMBA_CACHE_DIR`` unset): a kernel compiles and computes, and
    its cache lands in that folder."""
    from tests.support.other_user import interpreter_as

    if os.geteuid() == 0:
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            pytest.skip("running as root without setpriv: cannot act as another user")
        prefix = [setpriv, "--reuid=nobody", "--regid=nogroup", "--clear-groups"]
    else:
        prefix = []
    with tempfile.TemporaryDirectory() as tmp:  # under /tmp: pytest's own folders are its user's only
        root = Path(tmp)
        install, cache = root / "install", root / "cache"
        shutil.copytree(REPO / "simulation", install / "simulation", ignore=shutil.ignore_patterns("__pycache__"))
        cache.mkdir()
        os.chmod(cache, 0o777)
        os.chmod(root, 0o755)
        tree = [install, *install.rglob("*")]
        for path in tree:
            os.chmod(path, 0o555 if path.is_dir() else 0o444)
        try:
            argv = interpreter_as(prefix, root)
            at = argv.index("env") + 1
            argv[at:at] = ["-u", "NUMBA_CACHE_DIR", f"XDG_CACHE_HOME={cache}"]
            code = ("import sys; sys.path.insert(0, sys.argv[1]); import math, numpy as np; "
                    "from simulation.kernels.numeric import exp; import simulation; print(simulation.__file__); "
                    "print(exp(np.array([0.5, 2.0])).tolist() == [math.exp(0.5), math.exp(2.0)])")
            done = subprocess.run([*argv, "-c", code, str(install)], cwd=root, capture_output=True, text=True,
                                  timeout=600, check=False)
            assert done.returncode == 0, done.stderr[-2000:]
            assert done.stdout.split() == [str(install / "simulation" / "__init__.py"), "True"]
            user_folder = cache / "milpdesign" / "numba"
            assert list(user_folder.rglob("numeric.exp-*.nbi")), "no cache index in the user's cache folder"
            assert not list(install.rglob("*.nbi")), "numba wrote beside the read-only sources"
        finally:
            for path in tree:
                os.chmod(path, 0o755 if path.is_dir() else 0o644)


def test_declared_kernels_exist_with_the_declared_arity():
    import importlib

    from numba.core.registry import CPUDispatcher

    declared = set(warmup.ENTRY_SIGNATURES)
    used = set(warmup.COMMON).union(*warmup.PLANNER_KERNELS.values())
    assert used == declared
    assert set(warmup.PLANNER_KERNELS) == set(PLANNER_MODULES)
    arg_types = warmup._argument_types()
    for name, signature in warmup.ENTRY_SIGNATURES.items():
        module, function = name.split(".")
        kernel = getattr(importlib.import_module(f"simulation.kernels.{module}"), function)
        assert isinstance(kernel, CPUDispatcher), name
        assert len(inspect.signature(kernel.py_func).parameters) == len(signature.split()), name
        assert all(t in arg_types for t in signature.split()), name


# One process per planner: every kernel a few runs call from Python (dispatcher entries, not the
# callees compiled inside them), with the types of its arguments.
RECORD_CALLS = r"""
import json, sys
from numba.core.dispatcher import Dispatcher
from milpdesign.api import load_catalog, load_study
from milpdesign.tables.study_runs import StudyRuns
from simulation.run import simulate

planner, study = sys.argv[1:3]
calls = set()
original = Dispatcher._compile_for_args
def recording(self, *args, **kws):
    calls.add((self.py_func.__module__.rsplit(".", 1)[1] + "." + self.py_func.__name__,
               tuple(str(self.typeof_pyval(a)) for a in args)))
    return original(self, *args, **kws)
Dispatcher._compile_for_args = recording
specs = [s for s in StudyRuns.build(load_study(study), load_catalog()).specs() if s.planner == planner]
for spec in specs[:: max(1, len(specs) // 4)][:4]:
    assert simulate(spec).status != "failed"
print(json.dumps(sorted(calls)))
"""


@pytest.mark.parametrize("planner,study", [("AGD", "quick"), ("DARP", "quick"), ("MRTA", "quick"),
                                           ("AGD-W", "harbour-hetero"), ("DARP-W", "harbour-hetero")])
def test_runs_call_only_declared_signatures(planner, study):
    code = RECORD_CALLS.replace("sys.argv[1:3]", repr([planner, study]))
    done = _python(code, dict(os.environ, PYTHONPATH=str(REPO)))
    assert done.returncode == 0, done.stderr[-2000:]
    arg_types = warmup._argument_types()
    declared = {name: tuple(str(arg_types[t]) for t in warmup.ENTRY_SIGNATURES[name].split())
                for name in warmup.kernels_for([planner])}
    calls = json.loads(done.stdout)
    assert calls, "no kernel was called"
    for name, types in calls:
        assert name in declared, f"{planner} runs call {name}, which the warm-up does not compile for it"
        assert tuple(types) == declared[name], f"{name}: runs pass {types}, the warm-up declares {declared[name]}"


def test_compiles_once_then_only_checks_stamps(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # the stamps' folder (numba read its own at import)
    monkeypatch.setattr(warmup, "COMMON", ("numeric.exp", "numeric.log"))
    assert warmup.missing(["AGD-W"]) == ["numeric.exp", "numeric.log", "partition.best_cut"]
    assert warmup.compile_for_planners(["AGD-W"], progress=False) == 3
    assert warmup.missing(["AGD-W"]) == []
    assert not list(tmp_path.rglob("*.claim"))
    assert warmup.compile_for_planners(["AGD-W"], progress=False) == 0
    assert warmup.missing(["AGD"])[0] == "agd.channel_extents"  # another planner: only its own kernels


def test_a_module_claimed_by_another_process_is_left_to_it(tmp_path):
    (tmp_path / "partition.claim").touch()
    warmup._compile_unclaimed(["partition.best_cut"], tmp_path)
    assert not (tmp_path / "partition.best_cut").exists()


def test_a_process_waiting_on_the_lock_compiles_nothing_once_the_holder_is_done(tmp_path, monkeypatch):
    """The second of two first runs waits for the first one's warm-up, then finds its stamps."""
    import threading

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(warmup, "_start_helper", lambda *a: pytest.fail("a helper was started"))
    stamps = warmup._stamp_dir()
    stamps.mkdir(parents=True)
    compiled = []
    with warmup._machine_lock(stamps):
        waiter = threading.Thread(target=lambda: compiled.append(warmup.compile_for_planners(["MRTA"], progress=False)))
        waiter.start()
        waiter.join(timeout=1.0)
        assert waiter.is_alive(), "the second process did not wait for the lock"
        for name in warmup.kernels_for(["MRTA"]):  # what the holder's helpers would leave
            (stamps / name).touch()
    waiter.join(timeout=10)
    assert compiled == [0]
