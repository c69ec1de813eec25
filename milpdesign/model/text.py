"""User text on its way out: file-name slugs, Markdown/HTML escaping and CSV formula guards.

Every name a user writes (study titles, task, map and comparison names, catalog names) ends up in
three kinds of output, and each has one helper here that every writer uses:

- folders and file names: :func:`slug`, and :func:`unique_slugs` where two names could give the
  same slug (``"a b"`` and ``"a_b"``; a name of punctuation only): later ones get ``_2``, ``_3``;
- Markdown (rendered on a forge or by MkDocs, which pass inline HTML through): :func:`md` escapes
  the Markdown punctuation and ``<``/``>``/``&`` so ``<img src=x onerror=...>`` and ``# heading``
  stay text, and folds line breaks so a name cannot start a block;
- CSV opened in a spreadsheet: :func:`csv_cell` prefixes a cell starting with ``=``, ``+``, ``-``,
  ``@``, a tab or a carriage return with ``'`` (the OWASP CSV-injection rule, as the explorer's
  browser export does), except plain numbers such as ``-3.5``; :func:`csv_safe_frame` applies it
  to the text columns of a DataFrame before ``to_csv``.
"""
from __future__ import annotations

import re
from collections.abc import Iterable
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    import pandas as pd

T = TypeVar("T")

_SLUG_RUN = re.compile(r"[^a-z0-9]+")
# What can start markup mid-line (emphasis, code, links, images, tables, strikethrough, headings);
# '<', '>' and '&' become entities. A name's own '(' or '.' cannot form a link once '[' is escaped.
_MD_SPECIAL = re.compile(r"([\\`*\[\]#|~$]|(?<![A-Za-z0-9])_|_(?![A-Za-z0-9]))")  # intraword '_' is text
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def slug(text: str) -> str:
    """A file-system-safe name for a task or comparison: 'fixed planner (AGD)' -> 'fixed_planner_agd'."""
    return _SLUG_RUN.sub("_", text.lower()).strip("_")


def unique_slugs(names: Iterable[str], reserved: Iterable[str] = ()) -> dict[str, str]:
    """name -> a distinct non-empty slug, in the given order: a slug already taken (or in
    ``reserved``) gets ``_2``, ``_3``, ...; an empty slug becomes ``item``."""
    taken, out = set(reserved), {}
    for name in names:
        base = slug(name) or "item"
        word, k = base, 1
        while word in taken:
            k += 1
            word = f"{base}_{k}"
        taken.add(word)
        out[name] = word
    return out


def md(text: object) -> str:
    """``text`` as literal Markdown inline text: HTML special characters as entities, Markdown
    punctuation backslash-escaped, line breaks folded into spaces."""
    text = " ".join(str(text).split())
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return _MD_SPECIAL.sub(r"\\\1", text)


def md_code(text: object) -> str:
    """``text`` as a Markdown code span (for file names): backticks cannot end it early."""
    text = " ".join(str(text).split())
    fence = "`" * (max((len(m) for m in re.findall(r"`+", text)), default=0) + 1)
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def csv_cell(value: T) -> T | str:
    """A cell that a spreadsheet will not run as a formula (see the module docstring)."""
    if isinstance(value, str) and value.startswith(_FORMULA_START) and not _NUMBER.fullmatch(value):
        return "'" + value
    return value


def csv_safe_frame(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy of the DataFrame with :func:`csv_cell` applied to every text cell and column name."""
    from pandas.api.types import is_numeric_dtype
    out = frame.copy()
    for column in out.columns:
        if not is_numeric_dtype(out[column]):
            out[column] = out[column].map(csv_cell)
    out.columns = [csv_cell(c) if isinstance(c, str) else c for c in out.columns]
    return out
