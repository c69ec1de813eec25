"""Command-line argument checks: argparse ``type=`` checkers and path checks, each failing on one
line, and the parser class that prints them.

argparse calls a ``type=`` checker while parsing, so a bad path or number is refused before any
work starts; :class:`OneLineParser` prints the refusal as one line (``error: milpdesign simulate:
argument --workers: ...``) and exits with status 2, like every other input error.

Paths are checked for what the command will do with them: an input folder must exist and be a
folder; an output folder may not exist yet (it is created with its parents) but must not be a
file, nor lie under one, and its nearest existing folder must be writable; an output file must not
be a folder and its folder must already exist and be writable.
"""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

MAX_WORKERS = 256  # far above any core count we can use; catches a typo such as --workers 80000


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """``--help`` shows every option's default as ``(default: X)``, unless its help already names it
    in words or there is none to show (None, False: the option is off or its default is explained)."""

    def _get_help_string(self, action):
        text = action.help or ""
        shown = action.default is not None and action.default is not False and action.default != argparse.SUPPRESS
        if shown and "default" not in text and (action.option_strings or action.nargs == argparse.OPTIONAL):
            return f"{text} (default: %(default)s)"
        return text


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage block), exit status 2, and whose help
    shows the defaults (:class:`DefaultsHelpFormatter`; subcommand parsers are of this class too)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {' '.join(message.split())} (see {self.prog} --help)\n")


def workers(text: str) -> int:
    """--workers: an integer in 1..MAX_WORKERS."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number of processes, got {text!r}") from None
    if not 1 <= value <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(f"must be between 1 and {MAX_WORKERS}, got {value}")
    return value


def fraction(text: str) -> float:
    """A fraction in (0, 1], e.g. --coverage 0.9."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {text}")
    return value


def planner(text: str) -> str:
    """A planner of the registry (simulation.planners)."""
    from milpdesign.api import PLANNER_MODULES
    if text not in PLANNER_MODULES:
        raise argparse.ArgumentTypeError(f"unknown planner {text!r}; known: {', '.join(PLANNER_MODULES)}")
    return text


def objectives(text: str) -> tuple[str, ...]:
    """--objectives: 2 or 3 distinct objective names, comma-separated."""
    from milpdesign.api import OBJECTIVES
    names = tuple(n.strip() for n in text.split(","))
    if len(set(names)) != len(names) or not 2 <= len(names) <= 3 or any(n not in OBJECTIVES for n in names):
        raise argparse.ArgumentTypeError(f"need 2 or 3 distinct names from {','.join(OBJECTIVES)}, got {text!r}")
    return names


def fleet(text: str):
    """--fleet: the label format ``1 aerial_m V1 + 2 ground V2`` (``Fleet.parse``); the catalog's
    check of its modules comes with the study (:func:`milpdesign.cli.common.catalog_fleet`)."""
    from milpdesign.api import Fleet
    try:
        return Fleet.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _path(text: str) -> Path:
    if not text.strip():  # Path("") is the working folder: never what an empty argument meant
        raise argparse.ArgumentTypeError("empty path")
    return Path(text)


def cache_dir(text: str) -> Path:
    """--cache: a results-store folder, not empty text (which would mean the working folder); the
    store itself refuses a file in its place (simulation.store)."""
    return _path(text)


SCHEDULER_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def scheduler(text: str) -> str:
    """--scheduler: a Dask scheduler address ``[scheme://]host[:port]``, checked here so that a
    malformed one is refused before Dask parses it."""
    import urllib.parse
    if not text.strip() or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f"{text!r}: expected an address such as tcp://10.0.0.5:8786")
    parts = urllib.parse.urlsplit(text if "://" in text else f"tcp://{text}")
    if parts.scheme not in SCHEDULER_SCHEMES:
        raise argparse.ArgumentTypeError(f"{text}: unknown scheme {parts.scheme!r}; use one of "
                                         f"{', '.join(SCHEDULER_SCHEMES)}")
    try:
        port = parts.port
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text}: the port must be a number in 1..65535") from None
    if not parts.hostname or port == 0 or parts.path not in ("", "/") or parts.query or parts.fragment:
        raise argparse.ArgumentTypeError(f"{text}: expected [scheme://]host[:port], e.g. tcp://10.0.0.5:8786")
    return text


def input_dir(text: str) -> Path:
    """An existing folder to read from (e.g. --data)."""
    path = _path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text}: no such folder")
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a file, expected a folder")
    return path


def _existing_ancestor(path: Path) -> Path:
    for parent in path.absolute().parents:
        if parent.exists():
            return parent
    return Path(path.absolute().anchor)


def output_dir(text: str) -> Path:
    """A folder to write into, created with its parents if missing (e.g. --reports, solve --out)."""
    path = _path(text)
    if path.exists():
        if not path.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: is a file, expected a folder to write into")
        target = path
    else:
        target = _existing_ancestor(path)
        if not target.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: cannot create the folder: {target} is a file")
    if not os.access(target, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text}: folder {target} is not writable")
    return path


def output_file(text: str) -> Path:
    """A file to write, in an existing writable folder (e.g. table --out FILE.csv)."""
    path = _path(text)
    if path.is_dir() or text.endswith(("/", os.sep)):
        raise argparse.ArgumentTypeError(f"{text}: is a folder, expected a file name")
    folder = path.parent
    if not folder.exists():
        raise argparse.ArgumentTypeError(f"{text}: folder {folder} does not exist")
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: {folder} is a file, not a folder")
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise argparse.ArgumentTypeError(f"{text}: not writable")
    return path


def figure_file(text: str) -> Path:
    """An image file to write; its extension names a format matplotlib can save."""
    from matplotlib.backend_bases import FigureCanvasBase
    path = output_file(text)
    formats = FigureCanvasBase.get_supported_filetypes()
    if path.suffix.lstrip(".").lower() not in formats:
        raise argparse.ArgumentTypeError(f"{text}: unknown image format {path.suffix or '(none)'!r}; "
                                         f"use one of {', '.join('.' + f for f in sorted(formats))}")
    return path


def finite_non_negative(text: str) -> float:
    """A finite number >= 0 (energies, budgets)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value + 0.0  # -0 -> 0


def solver_name(text: str) -> str:
    """``milp``, ``pyomo`` or ``pyomo:<Pyomo solver>``, ``antichain`` or ``enumerate``."""
    name, colon, backend = text.partition(":")
    if name not in ("milp", "pyomo", "antichain", "enumerate") or (colon and (name != "pyomo" or not backend)):
        raise argparse.ArgumentTypeError(f"{text!r}: expected milp, pyomo, pyomo:<solver> (e.g. pyomo:cbc), "
                                         "antichain or enumerate")
    return text


def model_file(text: str) -> Path:
    """A .lp or .mps file to write (the structured model)."""
    path = output_file(text)
    if path.suffix.lower() not in (".lp", ".mps"):
        raise argparse.ArgumentTypeError(f"{text}: the model is written as .lp or .mps")
    return path


def positive(text: str) -> float:
    """A finite number > 0 (altitudes, tolerances in metres)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def waypoint_budget(text: str) -> int:
    """--max-waypoints: an integer >= 2 (a mission needs its first and last waypoint)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number of waypoints, got {text!r}") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"must be at least 2, got {value}")
    return value
