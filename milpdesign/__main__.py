"""``python -m milpdesign``: the command line."""
from milpdesign.cli import console

if __name__ == "__main__":
    console()
