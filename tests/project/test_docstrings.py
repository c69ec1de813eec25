"""Docstrings and comments of milpdesign/ and simulation/ state contracts, never timings or history.

A docstring or ``#`` comment says what code equals, its complexity and its units; how long it took
on some machine, and what it replaced, live in docs/performance.md (and the git log). This walks
every module's docstrings (module, class, function) and comments and fails on:

* a duration: a number followed by ms, us, CPU-s, seconds, min, minutes, hours, or by ``s`` where it reads
  as a measured time (``~0.03 s``, ``takes 53 s``, ``1.6 s per run``, ``53 s wall``);
* a speed ratio: ``38x faster``, ``2.4 % faster``, ``several times faster``, ``faster than ...``;
* history: ``was X, now Y``, ``(was ...)``, ``previously``, ``the previous version``, ``before these
  changes``.

Contracts with units in them do not trip it: ``time_s``, ``dt_s = 0.5``, "in seconds", a 900 s time
budget, a doctest's expected ``5 s up, 15 s cruise``.
"""
from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("milpdesign", "simulation")

_NUM = r"(?<![\w.])~?\d[\d.,]*(?:\s?-\s?\d[\d.,]*)?"  # 0.3, 1,026, 0.2-0.25; not the 1 of f1
_NUM_FIRST = _NUM.replace("~?", "", 1)
PATTERNS = {
    "duration": re.compile(_NUM + r" ?(?:ms|µs|us|CPU-s|CPU-h|(?:CPU )?seconds|minutes|hours|min)\b(?![-_])"
                           r"|(?<![\w.])(?:1|one) (?:second|minute|hour)\b"),  # not the ordinal of "2 second child"
    "duration in s": re.compile(
        r"(?:~ ?|\babout |\baround |\bmeasured:? |\btakes? |\btook |\bcosts? |\bcosting |\bagainst )"
        + _NUM_FIRST + r" ?s\b"
        r"|" + _NUM + r" ?s (?:wall|CPU|of (?:CPU|wall|compilation)"
        r"|per (?:run|query|solve|front|call|pair|row|robot|process))\b", re.I),
    "speed ratio": re.compile(r"(?:" + _NUM + r" ?(?:x|%)|\btimes) (?:faster|slower)\b"
                              r"|(?<!\bno )\bfaster than\b", re.I),
    "was X, now Y": re.compile(r"\bwas\b[^.;:]{0,80}?\bnow\b", re.I),
    "(was ...)": re.compile(r"\(was\b", re.I),
    "history": re.compile(
        r"\bpreviously\b|\b(?:previous|earlier|old) (?:version|release|code|implementation|array program)\b"
        r"|\bbefore (?:this|these|the) (?:change|changes|fix|rewrite|work)\b|\bused to be\b", re.I),
}


# contracts that would read as a timing: a heterogeneity row's mission time against a sub-fleet's
# ("1 % slower than a sub-fleet"), a float's resolution at a magnitude ("~0.1 ms at 1000 s")
ALLOWED = re.compile(r"(?:\d[\d.,]* ?% )?slower than (?:a |one |its )?sub-fleets?\b"
                     r"|~?\d[\d.,]* ?(?:ms|us|µs) at \d[\d.,]* ?s\b", re.I)


def _flat(text: str) -> tuple[str, list[int]]:
    """``text`` on one line (a figure may wrap: each line break and the indentation around it become
    one space; runs of spaces within a line stay), allowed phrases blanked, and for each character
    its offset in ``text``."""
    flat, origin, at = [], [], 0
    for brk in re.finditer(r"[ \t]*\n\s*", text):
        flat.append(text[at:brk.start()] + " ")
        origin += [*range(at, brk.start()), brk.start()]
        at = brk.end()
    flat.append(text[at:])
    origin += range(at, len(text))
    joined = ALLOWED.sub(lambda m: " " * len(m.group(0)), "".join(flat))
    return joined, origin


def texts(source: str):
    """(line, text) of every docstring (module, class, function) and every block of consecutive
    ``#`` comments (joined by line breaks) in ``source``; a docstring's line is its opening quote's."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc is not None:
                yield node.body[0].lineno, doc
    block, start, last = [], 0, -2
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type != tokenize.COMMENT:
            continue
        line = tok.start[0]
        if line != last + 1 and block:
            yield start, "\n".join(block)
            block = []
        if not block:
            start = line
        block.append(tok.string.lstrip("#"))
        last = line
    if block:
        yield start, "\n".join(block)


def findings(source: str) -> list[tuple[int, str, str]]:
    """(line, pattern name, matched text) of every timing or history in ``source``'s docstrings and
    comments; the line is where the match begins."""
    found = []
    for line, text in texts(source):
        flat, origin = _flat(text)
        for name, pattern in PATTERNS.items():
            found += [(line + text.count("\n", 0, origin[match.start()]), name, match.group(0))
                      for match in pattern.finditer(flat)]
    return sorted(found)


def modules():
    return sorted(path for package in PACKAGES for path in (ROOT / package).rglob("*.py"))


def test_modules_are_found():
    paths = {path.relative_to(ROOT).as_posix() for path in modules()}
    assert {"milpdesign/__init__.py", "simulation/planners/darp.py", "milpdesign/model/limits.py"} <= paths
    assert len(paths) > 100


@pytest.mark.parametrize("path", modules(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_timing_or_history(path):
    found = findings(path.read_text(encoding="utf-8"))
    assert not found, "\n".join(f"{path.relative_to(ROOT)}:{line}: {name}: {text!r}" for line, name, text in found)


PLANTED = [
    '"""Partition the map. 2 ms for 2 robots, 6 ms for 6."""',
    'def f():\n    """Cost: ~0.1 ms per run."""',
    'class C:\n    """Solves the front in ~0.03 s."""',
    'x = 1  # Case Study I: 1026 runs in 53 s wall; 20 000 such runs take about 17 min',
    '# the sweep takes 1.6 s per run\nx = 1',
    '"""Cached on disk; a process then loads them in about 3 CPU-s."""',
    '"""The compiled port is several times faster."""',
    '"""The bisector is 2.4 % faster on random waypoints."""',
    '"""38x faster than rsplan."""',
    '"""A float array: measured faster than int64 ones."""',
    '"""The compile cost was 77 CPU-s, now 50."""',
    '# the first job takes 78 s (was 96 s)\nx = 1',
    '"""Previously the cache was kept across boxes."""',
    '"""The previous version cached stage-1 answers."""',
    '"""Against 14 s before these changes."""',
    '# the matching\n# costs about 0.3 s at 200 nodes\nx = 1',
]
CONTRACTS = [
    '"""Times in seconds (``time_s``); ``dt_s = 0.5`` is the default step."""',
    'def f(time_s: float, dt_s: float = 0.5):\n    """Mission time in seconds, from launch to the last robot home."""',
    '"""Case Study I: area x required coverage at a 900 s time budget, least cost."""',
    '"""\n>>> round(t, 6)  # 5 s up to 5 m/s, 75 m cruise (15 s), 5 s down\n25.0\n"""',
    '"""stage 1   min f1  s.t.  f_j < u_j (all j)"""',
    '"""O(n log n) in the number of samples; bit-identical to the numpy version."""',
    '"""A subregion predicts no faster than splitting it; rows more than 1 % slower than a sub-fleet."""',
    '"""Stages: 0 enter, 1 loop head, 2 second child; each kernel does what the code it replaced did."""',
    '"""Seconds: ``cpu_s`` sums the runs\' CPU times, ``wall_s`` the whole call."""',
    'LEASE_S = 30.0  # a claim not renewed for this long belongs to a crashed process',
    '"""Front at 0 s and 0 Wh for a 0.5 m area; 12 m/s at most; 95 % coverage."""',
    '"""The robot was assigned this region; regions now and then overlap."""',
    '"""Times are float32 (2^-24 relative: ~0.1 ms at 1000 s)."""',
]


@pytest.mark.parametrize("source", PLANTED)
def test_a_planted_timing_or_history_is_found(source):
    assert findings(source), source


@pytest.mark.parametrize("source", CONTRACTS)
def test_a_contract_with_units_is_not_flagged(source):
    assert findings(source) == []


def test_a_finding_names_its_own_line():
    source = 'x = 1\n\n# first line\n# takes ~5 ms\ny = 2\n\n\ndef f():\n    """Sum.\n\n    Now 2.4 %\n    faster."""\n'
    assert findings(source) == [(4, "duration", "~5 ms"), (11, "speed ratio", "2.4 % faster")]
