"""``milpdesign table``: a study's design tables from the results store (no new simulation)."""
from __future__ import annotations

import json

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "table", "design table(s) of a study from the results store (no new simulation)")
    common.add_query(p)
    p.add_argument("--out", type=cli_args.output_file, default=None, metavar="FILE.csv",
                   help="write CSV instead of printing")
    common.add_json(p, "the design table(s)")
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import csv_safe_frame, design_tables, select_tasks, unique_slugs
    study = common.load_study(args)
    names = [t.name for t in select_tasks(study, args.task)]
    words = unique_slugs(names)
    outs = {name: args.out if len(names) == 1 else args.out.with_name(f"{args.out.stem}_{words[name]}.csv")
            for name in names} if args.out else {}
    common.guard(args, study, files=outs.values())
    found = design_tables(study, common.load_catalog(args), cache=args.cache, task=args.task, coverage=args.coverage)
    if args.json:  # pandas writes NaN as null: strict JSON
        print(json.dumps({"study": study.name, "tables": {name: json.loads(table.to_json(orient="records"))
                                                          for name, table in found.items()}}, indent=2))
        return 0
    for name, table in found.items():
        if args.out:
            out = outs[name]
            csv_safe_frame(table).to_csv(out, index=False)
            print(f"{name}: {len(table)} rows, {int(table['feasible'].sum())} feasible -> {out}")
        else:
            print(f"# {name}\n{table.to_string(index=False)}")
    return 0
