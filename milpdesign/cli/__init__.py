"""The command line (``milpdesign``): argument parsing (``args``) and the commands (``main``), which
call the API and format the values it returns."""
from milpdesign.cli.main import console, main

__all__ = ["console", "main"]
