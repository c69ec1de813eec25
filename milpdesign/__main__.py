"""``python -m milpdesign``: the command line."""
import sys

from milpdesign.cli import main

if __name__ == "__main__":
    sys.exit(main())
