"""``python -m milpdesign``: the command line."""
import sys

from .cli import main

sys.exit(main())
