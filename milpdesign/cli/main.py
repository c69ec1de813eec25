"""The ``milpdesign`` command line's entry point: the parser of every subcommand, the dispatch to
its handler, and errors mapped to exit statuses.

Every subcommand has ``--help``. Bad input prints one line ``error: <file>, row N, field 'x': ...``
and exits with status 2; a task no design can meet exits with status 1. Results go to stdout;
progress bars and diagnostics go to stderr (``-q`` silences them, ``-v`` adds debug lines) through
:mod:`logging`. A new subcommand is one module in :mod:`milpdesign.cli.commands` (``add_parser``,
``handle``), listed in its ``COMMANDS``.
"""
from __future__ import annotations

import argparse
import atexit
import logging
import os
import shlex
import sys

from milpdesign.cli import args as cli_args, common
from milpdesign.cli.commands import COMMANDS

log = logging.getLogger("milpdesign")


def build_parser() -> argparse.ArgumentParser:
    parser = cli_args.OneLineParser(prog="milpdesign", description=(
        "Exact Pareto fronts of cost, energy and mission time for heterogeneous robot fleets: robots, "
        "modules, batteries and planner chosen together."))
    parser.add_argument("--version", action=_Version)
    common.add_verbosity(parser, False)
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


class _Version(argparse.Action):
    """``--version``: argparse's version action, with the version read only when asked for (the
    installed metadata is not read by any other command)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="show program's version number and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        from milpdesign import __version__

        print(f"{parser.prog} {__version__}")
        parser.exit()


def _simulate_hint(args) -> str:
    """The simulate command for the user's own study, catalog and store."""
    words = ["milpdesign", "simulate", str(args.study)]
    for option in ("data", "cache"):
        if getattr(args, option, None) is not None:
            words += [f"--{option}", str(getattr(args, option))]
    return shlex.join(words)


def _configure_logging(args) -> None:
    level = logging.WARNING if args.quiet else logging.DEBUG if args.verbose else logging.INFO
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s" if args.verbose else "%(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False


def _error_status(exc: Exception, args) -> int | None:
    """The exit status of a user-facing error, after its one line on stderr; None for any other
    exception (a bug: its traceback is shown). The error classes come from the API only when an
    error is raised, so a command's start loads nothing for them."""
    from milpdesign.api import InputError, MissingBackendError, MissingResultsError, NoDesignError, SetupError
    if isinstance(exc, MissingResultsError):
        print(f"error: {exc}; run `{_simulate_hint(args)}` first", file=sys.stderr)
        return 2
    if isinstance(exc, InputError | MissingBackendError | SetupError):
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if isinstance(exc, NoDesignError):
        print(f"no design meets the task: {exc}", file=sys.stderr)
        return 1
    return None


def console() -> None:
    """The ``milpdesign`` console script: :func:`main`, then a fast exit. The exit handlers run and
    the streams are flushed as on a normal exit; only the interpreter's teardown of every module
    and object is skipped (the OS frees the memory anyway)."""
    try:
        code = main()
    except SystemExit as exc:  # argparse's --help, --version and usage errors
        code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
        if not isinstance(exc.code, int | None):
            print(exc.code, file=sys.stderr)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader left while the last output was buffered
        code = 141
    sys.stderr.flush()
    os._exit(code)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    _configure_logging(args)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted: finished runs are in the store; re-run the same command to resume", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `milpdesign ... | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except Exception as exc:
        status = _error_status(exc, args)
        if status is None:
            raise
        return status
