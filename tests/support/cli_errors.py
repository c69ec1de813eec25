"""Bad input through the command line: a valid study file to spoil, the spoiling, the in-process
run, and the check that the refusal is one line naming what is wrong (exit 2, no traceback)."""
from __future__ import annotations

from milpdesign.cli import main

STUDY = """\
name = "t"
planners = ["AGD", "DARP"]

[[maps]]
name = "M"
width_m = 100
height_m = 200
n_targets = 3
target_seed = 1

[fleet]
max_per_type = { aerial_m = 2, aerial_l = 1, ground = 1 }
max_total = 3

[[tasks]]
name = "cover"
requirements = [{ map = "M", coverage = 0.9 }]

[[comparisons]]
name = "AGD only"
fixed_planner = "AGD"

[simulation]
cell_m = 2.0
"""


def run_cli(argv, capsys) -> tuple[int, str]:
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse refusals
        code = exc.code
    return code, capsys.readouterr().err


def assert_one_line_error(code: int, err: str, *names: str) -> None:
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for name in names:
        assert name in lines[0], (name, lines[0])


def edit(text: str, *pairs: str) -> str:
    for old, new in zip(pairs[::2], pairs[1::2]):
        assert old in text, old
        text = text.replace(old, new, 1)
    return text
