"""``milpdesign store``: check the results store, or salvage its readable runs into a new one."""
from __future__ import annotations

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "store", "check the results store, or salvage its readable runs into a new one")
    p.add_argument("action", choices=("check", "salvage"),
                   help="check: full integrity check and decode of every record (read-only); "
                        "salvage: copy every readable run into a new store (--out)")
    p.add_argument("--out", type=cli_args.output_dir, default=None, metavar="DIR",
                   help="salvage: new store folder (default: the cache folder's name + '-salvaged')")
    common.add_cache(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import InputError, cache_path, check_store, default_store_path, salvage
    cache = cache_path(args.cache)
    path = default_store_path(cache)
    if args.action == "check":
        print(check_store(path))
        return 0
    out = args.out if args.out is not None else cache.with_name(cache.name + "-salvaged")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(out, "--out must be a new or empty folder")
    if not path.exists():
        raise InputError(path, "no results store to salvage")
    copied, lost = salvage(path, default_store_path(out))
    print(f"salvaged {copied} runs into {out} ({lost} unreadable records lost); `milpdesign simulate STUDY "
          f"--cache {out}` re-runs only what is missing")
    return 0 if lost == 0 else 1
