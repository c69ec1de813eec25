"""User-facing input errors: one line naming the file, the row (CSV) or key (TOML) and the field."""
from __future__ import annotations


class InputError(ValueError):
    """Bad user input. The CLI prints ``str(error)`` on one line and exits with status 2."""

    def __init__(self, path: object, message: str, row: int | None = None, field: str | None = None,
                 key: str | None = None) -> None:  # path: a file, or the option or argument at fault
        where = str(path)
        if row is not None:
            where += f", row {row}"
        if key is not None:  # the table holding the field, e.g. 'fleet.max_per_type' in a TOML file
            where += f", key '{key}'"
        if field is not None:
            where += f", field '{field}'"
        super().__init__(f"{where}: {' '.join(str(message).splitlines())}")  # one line, always


class NoDesignError(RuntimeError):
    """No design meets the task under the given constraints; the message says why."""


class MissingResultsError(RuntimeError):
    """The results store lacks runs a query needs (tabulate the study first)."""
