"""The command line (``milpdesign``): argument parsing (``args``) and the commands (``main``), which
call the API and format the values it returns."""
from milpdesign.cli.main import main

__all__ = ["main"]
