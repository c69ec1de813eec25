"""One validator for the files a user writes: catalogs (CSV) and study files (TOML).

Every check raises :class:`~milpdesign.model.errors.InputError`, one line naming the file, the row (CSV)
or the key (TOML) and the field::

    actuation.csv, row 3, field 'v_max_mps': must be in (0, 100] m/s, got 1e+308
    cs1.toml, key 'fleet.max_per_type', field 'ground': must be an integer, got '3'

- Files (:func:`read_bytes`): a regular file (a device, pipe or socket is refused before it is
  opened), at most a stated size (:mod:`milpdesign.model.limits`).
- Text (:func:`read_text`): read as bytes and decoded as UTF-8; a leading byte-order mark is
  dropped (editors on Windows write one); any other encoding is refused with the byte offset,
  line and column of the first undecodable byte.
- CSV (:func:`read_csv`): the header must name every expected column once and nothing else;
  every data row must have exactly as many fields as the header (an extra trailing field is an
  error, not silently dropped); blank lines are skipped; rows are numbered as lines of the file
  (the header is row 1).
- TOML (:class:`Table`): every value is type-checked before use: a table where a table is
  expected, an array where an array is expected (a string is never iterated as characters),
  booleans as booleans (``"false"`` is refused, and ``true`` is not the number 1), numbers
  within a stated :class:`Range`.

Which keys a study table has and of which kind is declared once in :mod:`milpdesign.model.schema`
(it says why this layer, made table-driven, rather than pydantic); the limits are in
:mod:`milpdesign.model.limits`.
"""
from __future__ import annotations

import csv
import io
import os
import re
import stat
import sys
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from milpdesign.model.errors import InputError

_BOM = b"\xef\xbb\xbf"
_SHOWN_CHARS = 60  # longest value quoted in a message


def show(value: object) -> str:
    """A value as quoted in a message: its repr, cut to a readable length."""
    text = repr(value)
    return text if len(text) <= _SHOWN_CHARS else text[:_SHOWN_CHARS - 3] + "..."


def _plain(x: float) -> str:
    return str(x) if isinstance(x, int) else str(int(x)) if x.is_integer() and abs(x) < 1e15 else f"{x:g}"


@dataclass(frozen=True)
class Range:
    """A closed physical range ``[low, high]`` (``(low, high]`` when ``low_open``), with its unit."""

    low: float
    high: float
    unit: str = ""
    low_open: bool = False
    integer: bool = False

    def __str__(self) -> str:
        text = f"{'(' if self.low_open else '['}{_plain(self.low)}, {_plain(self.high)}]"
        return f"{text} {self.unit}" if self.unit else text

    def problem(self, value: float, text: str | None = None) -> str | None:
        """Why ``value`` (written as ``text``) is out of range, None when it is fine. NaN and
        infinities are out."""
        shown = show(value) if text is None else text
        above_low = self.low < value if self.low_open else self.low <= value
        if not (above_low and value <= self.high):
            kind = "an integer" if self.integer else "a number"
            return f"must be {kind} in {self}, got {shown}"
        if value != 0 and abs(value) < sys.float_info.min:
            return f"must be a normal number, got the subnormal {shown} (too close to 0 to compute with)"
        if self.integer and value != int(value):
            return f"must be an integer, got {shown}"
        return None


def read_bytes(path: Path | str, what: str, max_bytes: int) -> bytes:
    """The bytes of ``path``, which must be a regular file (not a folder, device, pipe or socket:
    reading those can block forever or never end) of at most ``max_bytes``."""
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise InputError(path, f"{what} not found") from None
    except OSError as exc:
        raise InputError(path, f"cannot read {what}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(path, f"is a folder, expected {what}")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(path, f"is not a regular file (a device, pipe or socket), expected {what}")
    if st.st_size > max_bytes:
        raise InputError(path, f"{st.st_size:,} bytes, more than the limit of {max_bytes:,} for {what}")
    try:
        # O_NONBLOCK: had the file been swapped for a pipe since stat(), open would not block
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise InputError(path, f"is not a regular file, expected {what}")
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise InputError(path, f"cannot read {what}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise InputError(path, f"more than the limit of {max_bytes:,} bytes for {what}")
    return data


def read_text(path: Path | str, what: str, max_bytes: int) -> str:
    """The UTF-8 text of ``path`` (BOM dropped), a regular file of at most ``max_bytes``;
    ``what`` names the file in messages."""
    path = Path(path)
    data = read_bytes(path, what, max_bytes)
    skip = len(_BOM) if data.startswith(_BOM) else 0
    try:
        return data[skip:].decode("utf-8")
    except UnicodeDecodeError as exc:
        at = exc.start + skip
        line = data.count(b"\n", 0, at) + 1
        column = at - (data.rfind(b"\n", 0, at) + 1) + 1
        raise InputError(path, f"not UTF-8 text{_likely_encoding(data)}: byte 0x{data[at]:02x} at byte offset {at} "
                         f"(line {line}, column {column}) is not valid UTF-8; save the file as UTF-8") from None


def _likely_encoding(data: bytes) -> str:
    """``" (it looks like <encoding>)"`` for bytes that are not UTF-8, or "" when no guess is sound:
    a UTF-16 byte-order mark, else single-byte text (Latin-1 / Windows-1252: every byte decodes)."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        return " (it looks like UTF-16: it starts with a UTF-16 byte-order mark)"
    try:
        data.decode("cp1252")
    except UnicodeDecodeError:
        return ""
    return " (it looks like Latin-1 or Windows-1252)"


def read_csv(path: Path | str, columns: Sequence[str], what: str, optional: Sequence[str] = (), *,
             max_bytes: int) -> list[tuple[int, dict[str, str]]]:
    """(row number, {column: stripped text}) for every data row of a CSV with exactly ``columns``;
    those in ``optional`` may be absent (then read as empty text)."""
    path = Path(path)
    reader = csv.reader(io.StringIO(read_text(path, what, max_bytes), newline=""), strict=True)
    try:
        header = next((r for r in reader if any(c.strip() for c in r)), None)
        if header is None:
            raise InputError(path, f"empty file: expected a header with {', '.join(columns)}", row=1)
        header_row = reader.line_num
        header = [h.strip() for h in header]
        for i, name in enumerate(header):
            if name in header[:i]:
                raise InputError(path, f"duplicate column {name!r} (columns {header.index(name) + 1} and {i + 1})",
                                 row=header_row, field=name)
        missing = [c for c in columns if c not in header and c not in optional]
        if missing:
            other = next((sep for sep in (";", "\t", "|") if len(header) == 1 and sep in header[0]), None)
            hint = f" (the header is one column holding {other!r}: the file must be comma-separated)" if other else ""
            raise InputError(path, f"missing column(s): {', '.join(missing)}{hint}", row=header_row, field=missing[0])
        unknown = [h for h in header if h not in columns]
        if unknown:
            raise InputError(path, f"unknown column(s): {', '.join(map(repr, unknown))}; expected "
                             f"{', '.join(columns)}", row=header_row, field=unknown[0])
        rows = []
        for record in reader:
            if not any(c.strip() for c in record):
                continue
            row = reader.line_num
            if len(record) > len(header):
                raise InputError(path, f"{len(record)} fields but the header has {len(header)}: extra "
                                 f"{show(','.join(record[len(header):]))} after the last column", row=row,
                                 field=header[-1])
            if len(record) < len(header):
                raise InputError(path, f"{len(record)} fields but the header has {len(header)}", row=row,
                                 field=header[len(record)])
            rows.append((row, {**dict.fromkeys(optional, ""), **{h: c.strip() for h, c in zip(header, record)}}))
    except csv.Error as exc:
        raise InputError(path, f"not valid CSV: {exc}", row=reader.line_num) from None
    if not rows:
        raise InputError(path, "no data rows")
    return rows


# A CSV number as people and spreadsheets write it; Python's float() also takes "1_000" and
# non-ASCII digits (Arabic-Indic, full-width), which no other reader of the file would. inf and
# nan pass here and meet the range check.
_DECIMAL = re.compile(r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)", re.IGNORECASE)


def csv_number(path: Path, row: int, field: str, text: str, rng: Range) -> float:
    """One CSV cell as a number within ``rng``: plain decimal or exponent notation in ASCII digits
    (no digit separators such as ``1_000`` or ``1,000``)."""
    if not _DECIMAL.fullmatch(text):
        hint = " (write it without digit separators)" if "_" in text else ""
        raise InputError(path, f"not a number: {show(text)}{hint}", row=row, field=field)
    value = float(text)
    problem = rng.problem(value, text)
    if problem:
        raise InputError(path, problem, row=row, field=field)
    return int(value) if rng.integer else value


_MISSING = object()


@dataclass(frozen=True)
class Table:
    """A TOML table at ``key`` (dotted, ``None`` for the file's top level) of file ``path``.

    Getters check the type of a field before it is used and fail naming file, key and field.
    """

    path: Path | str  # or what holds the table when it is not a file (an API argument)
    key: str | None
    data: dict
    label: str | None = None  # what the table is, prefixed to messages ("map 'harbour'")

    def fail(self, field: str | None, message: str) -> NoReturn:
        raise InputError(self.path, f"{self.label}: {message}" if self.label else message, key=self.key, field=field)

    def _sub(self, field: str) -> str:
        return f"{self.key}.{field}" if self.key else field

    def __contains__(self, field: str) -> bool:
        return field in self.data

    def check_keys(self, allowed: Collection[str]) -> None:
        for name in self.data:
            if name not in allowed:
                self.fail(name, f"unknown key {name!r}; expected one of {', '.join(sorted(allowed))}")

    def _get(self, field: str, default, kind: str):
        if field in self.data:
            return self.data[field]
        if default is _MISSING:
            self.fail(field, f"missing: {kind} is required here")
        return default

    def number(self, field: str, rng: Range, default: Any = _MISSING, value: Any = _MISSING) -> Any:
        """A number within ``rng`` (``value`` checks an element of an array under this field name)."""
        value = self._get(field, default, "a number") if value is _MISSING else value
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(field, f"must be {'an integer' if rng.integer else 'a number'}, got {show(value)}")
        if rng.integer and not isinstance(value, int):  # TOML 3.0 is a float: no silent float -> int
            self.fail(field, f"must be an integer (written without a decimal point), got {show(value)}")
        problem = rng.problem(value)
        if problem:
            self.fail(field, problem)
        return int(value) if rng.integer else float(value)

    def string(self, field: str, default: object = _MISSING, choices: Sequence[str] | None = None,
               value: object = _MISSING) -> str:
        value = self._get(field, default, "a string") if value is _MISSING else value
        if not isinstance(value, str):
            self.fail(field, f"must be a string, got {show(value)}")
        if choices is not None and value not in choices:
            self.fail(field, f"unknown value {value!r}; expected one of {', '.join(choices)}")
        return value

    def boolean(self, field: str, default: object = _MISSING) -> bool:
        value = self._get(field, default, "true or false")
        if not isinstance(value, bool):
            self.fail(field, f"must be true or false (unquoted), got {show(value)}")
        return value

    def array(self, field: str, default: object = _MISSING) -> list:
        value = self._get(field, default, "an array")
        if not isinstance(value, list):
            self.fail(field, f"must be an array [...], got {show(value)}")
        return value

    def strings(self, field: str, default: object = _MISSING, choices: Sequence[str] | None = None) -> list[str]:
        """An array of distinct strings (each from ``choices`` when given)."""
        values = self.array(field, default)
        for i, value in enumerate(values):
            self.string(f"{field}[{i}]", choices=choices, value=value)
            if value in values[:i]:
                self.fail(f"{field}[{i}]", f"{value!r} is listed twice")
        return values

    def table(self, field: str, default: object = _MISSING) -> Table:
        value = self._get(field, default, f"a table [{self._sub(field)}]")
        if not isinstance(value, dict):
            self.fail(field, f"must be a table (e.g. {field} = {{ key = value }} or [{self._sub(field)}]), "
                      f"got {show(value)}")
        return Table(self.path, self._sub(field), value, self.label)

    def tables(self, field: str) -> list[Table]:
        """An array of tables (``[[field]]`` or ``field = [{...}, ...]``); absent means empty."""
        value = self.data.get(field, [])
        if not isinstance(value, list):
            self.fail(field, f"must be an array of tables ({field} = [{{ ... }}, ...] or [[...]] sections), "
                      f"got {show(value)}")
        out = []
        for i, item in enumerate(value):
            if not isinstance(item, dict):
                self.fail(f"{field}[{i}]", f"must be a table {{ ... }}, got {show(item)}")
            out.append(Table(self.path, f"{self._sub(field)}[{i}]", item, self.label))
        return out
