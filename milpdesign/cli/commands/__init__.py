"""The subcommands, one module each: ``add_parser(subparsers)`` adds the command's parser (its
``func`` default is the module's ``handle``), ``handle(args) -> int`` runs it and returns the exit
status. :data:`COMMANDS` is the order ``milpdesign --help`` lists them in."""
from milpdesign.cli.commands import (
    catalog,
    explore,
    mission,
    phase,
    plot_plan,
    plot_trajectory,
    query,
    report,
    robot,
    run,
    simulate,
    solve,
    store,
    table,
    trajectory,
)

COMMANDS = (catalog, robot, simulate, table, solve, query, run, report, explore, phase, store, plot_trajectory,
            plot_plan, trajectory, mission)
