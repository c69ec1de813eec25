"""The command line (``milpdesign``): the entry point (``main``), one module per subcommand
(``commands``), their shared options and loading (``common``) and argument checks (``args``). It
calls the API (:mod:`milpdesign.api`, its only door to the project) and formats the values it returns."""
from milpdesign.cli.main import console, main

__all__ = ["console", "main"]
