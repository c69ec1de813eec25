"""Invariants every generated report text must satisfy, checked on the Markdown itself.

``check_report_text(text)`` returns the problems found (empty when the text is clean), each as
``"line N: what is wrong: excerpt"``:

- no ``nan`` anywhere (a value computed from an empty set leaked into the text);
- every sentence (paragraphs, list items, captions) starts with a capital letter, a digit, inline
  code or an identifier such as ``aerial_m`` (identifiers keep their case);
- a count agrees with its noun and verb: "1 design is", "2 designs are", "0 designs";
- a count equals the number of items listed after it: items after a colon separated by "; "
  within the sentence, or the rows of the table / items of the list right after a paragraph that
  opens with the count (or ends with a colon after it). "the first 8 of 9" states that 8 are
  listed out of 9;
- no empty explanation: a paragraph ending with a colon is followed by a table, list or figure; no
  section without content; no empty parentheses.

The checks are textual (regular expressions over the report's own sentence forms), so they judge
any Markdown the reports use: tables, bullet lists, figures, headings and paragraphs separated by
blank lines.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

NOUNS = ("design", "fleet", "point", "row", "run", "robot", "target", "task", "comparison", "combination",
         "planner", "item", "type", "map", "variant")
_NOUN = "|".join(NOUNS)
_NUM = r"(?<![\w.,/-])(\d[\d,]*)"
_PLURAL_AFTER_ONE = re.compile(rf"(?<![\w.,/-])1 (?:[A-Za-z-]+ )?(?:{_NOUN})s\b")
_SINGULAR_AFTER_MANY = re.compile(rf"{_NUM} (?:[A-Za-z-]+ )?(?:{_NOUN})\b(?!-| x | [a-z]+s\b|:)")
_PLURAL_VERB_AFTER_ONE = re.compile(r"(?<![\w.,/-])1 (?:[A-Za-z-]+ )?(?:are|have|were)\b")
_SINGULAR_VERB_AFTER_MANY = re.compile(rf"{_NUM} (?:[A-Za-z-]+ )?(?:is|has|was)\b")
_COUNT = re.compile(rf"{_NUM} (?!of\b|x\b|and\b|or\b|to\b)([a-z][\w-]{{2,}})")
_FIRST_OF = re.compile(r"\bfirst (\d[\d,]*) of (\d[\d,]*)\b")
_NAN = re.compile(r"\bnan\b", re.IGNORECASE)
_SENTENCE_END = re.compile(r"(?<=[.!?])\s+(?=\S)")
_ABBREVIATIONS = ("e.g.", "i.e.", "etc.", "vs.", "cf.")


@dataclass(frozen=True)
class Block:
    kind: str  # heading, table, list, figure, caption, code, paragraph
    line: int  # 1-based line of its first line
    lines: tuple[str, ...]

    @property
    def items(self) -> int:
        """Rows of a table (header and rule excluded) or items of a list."""
        if self.kind == "table":
            return max(0, len(self.lines) - 2)
        return sum(1 for s in self.lines if s.startswith("- "))


def _kind(first: str) -> str:
    if first.startswith("#"):
        return "heading"
    if first.startswith("|"):
        return "table"
    if first.startswith("- "):
        return "list"
    if first.startswith("!["):
        return "figure"
    if first.startswith("```"):
        return "code"
    if first.startswith("*") and first.endswith("*") and not first.startswith("**"):
        return "caption"
    return "paragraph"


def blocks(text: str) -> list[Block]:
    """Markdown split at blank lines (and around headings); fenced code kept whole."""
    out, current, start, fence = [], [], 0, False
    for i, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped.startswith("```"):
            fence = not fence
        if not fence and (not stripped or stripped.startswith("#")) and current:
            out.append(Block(_kind(current[0]), start, tuple(current)))
            current = []
        if stripped:
            if not current:
                start = i
            current.append(stripped)
            if not fence and stripped.startswith("#"):
                out.append(Block("heading", i, (stripped,)))
                current = []
    if current:
        out.append(Block(_kind(current[0]), start, tuple(current)))
    return out


def sentences(text: str) -> list[str]:
    parts, out = _SENTENCE_END.split(text), []
    for part in parts:
        if out and out[-1].endswith(_ABBREVIATIONS):
            out[-1] += " " + part
        else:
            out.append(part)
    return out


def _prose(block: Block) -> list[tuple[int, str]]:
    """(line, text) of each prose unit of a block: the paragraph, each list item, the caption."""
    if block.kind == "paragraph":
        return [(block.line, " ".join(block.lines))]
    if block.kind == "list":
        return [(block.line + i, s[2:]) for i, s in enumerate(block.lines) if s.startswith("- ")]
    if block.kind == "caption":
        return [(block.line, block.lines[0].strip("*"))]
    return []


def _excerpt(text: str, width: int = 70) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."


def _starts_well(sentence: str) -> bool:
    s = sentence.lstrip("*_[(\"' ")
    if not s or s[0] == "`" or s[0].isupper() or s[0].isdigit() or not s[0].isalpha():
        return True
    return "_" in s.split(" ", 1)[0]


def _number(text: str) -> int:
    return int(text.replace(",", ""))


def _agreement(line: int, sentence: str) -> list[str]:
    problems = []
    for rx, what in ((_PLURAL_AFTER_ONE, "plural noun after 1"), (_PLURAL_VERB_AFTER_ONE, "plural verb after 1")):
        for m in rx.finditer(sentence):
            problems.append(f"line {line}: {what}: '{m.group(0)}'")
    for rx, what in ((_SINGULAR_AFTER_MANY, "singular noun after a count other than 1"),
                     (_SINGULAR_VERB_AFTER_MANY, "singular verb after a count other than 1")):
        for m in rx.finditer(sentence):
            before = sentence[:m.start()].split()
            label = before and before[-1][:1].isupper()  # "Task 2 is": a name, not a count
            if _number(m.group(1)) != 1 and not label:
                problems.append(f"line {line}: {what}: '{m.group(0)}'")
    return problems


def _expected(sentence: str, stated: int) -> tuple[int, str | None]:
    """How many items a sentence says it lists: ``stated``, or K of "the first K of N" (N == stated)."""
    m = _FIRST_OF.search(sentence)
    if not m:
        return stated, None
    k, n = _number(m.group(1)), _number(m.group(2))
    return k, (None if n == stated or stated == k else f"says 'first {k} of {n}' after a count of {stated}")


def _top_level_colon(text: str, start: int) -> int:
    """Index of the first ': ' after ``start`` outside parentheses, or -1."""
    depth = text[:start].count("(") - text[:start].count(")")
    for i in range(start, len(text) - 1):
        depth += {"(": 1, ")": -1}.get(text[i], 0)
        if depth <= 0 and text[i:i + 2] == ": ":
            return i
    return -1


def _inline_list(line: int, sentence: str) -> list[str]:
    """'N things ...: a; b; c.': the count before the colon equals the items after it."""
    m = _COUNT.search(sentence)
    colon = _top_level_colon(sentence, m.end()) if m else -1
    if colon < 0:
        return []
    items = sentence[colon + 2:].rstrip(".")
    if "; " not in items:
        return []
    stated = _number(m.group(1))
    expected, clash = _expected(sentence, stated)
    n = items.count("; ") + 1
    problems = [f"line {line}: {clash}: {_excerpt(sentence)}"] if clash else []
    if n != expected:
        problems.append(f"line {line}: states {stated} {m.group(2)} but lists {n}: {_excerpt(sentence)}")
    return problems


def _block_list(paragraph: Block, following: Block) -> list[str]:
    """A paragraph that opens with a count (or ends with a colon after one) and the table/list after it."""
    text = " ".join(paragraph.lines)
    parts = sentences(text)
    first, last = parts[0].lstrip("*_ "), parts[-1]
    m = _COUNT.match(first)
    if m is None and last.endswith(":"):
        m = _COUNT.search(last)
    if m is None:
        return []
    stated = _number(m.group(1))
    expected, clash = _expected(text, stated)
    problems = [f"line {paragraph.line}: {clash}: {_excerpt(text)}"] if clash else []
    if following.items != expected:
        problems.append(f"line {paragraph.line}: states {stated} {m.group(2)} but the {following.kind} after it "
                        f"lists {following.items}: {_excerpt(text)}")
    return problems


def check_report_text(text: str) -> list[str]:
    """Every violation of the report-text invariants in ``text`` (a report README), in line order."""
    problems = []
    for i, line in enumerate(text.splitlines(), start=1):
        if _NAN.search(line):
            problems.append(f"line {i}: 'nan' in the text: {_excerpt(line.strip())}")
        if re.search(r"\(\s*\)", line):
            problems.append(f"line {i}: empty parentheses: {_excerpt(line.strip())}")
    parts = blocks(text)
    for b, nxt in zip(parts, [*parts[1:], None]):
        if b.kind == "heading" and (nxt is None or (nxt.kind == "heading" and
                                    len(nxt.lines[0].split()[0]) <= len(b.lines[0].split()[0]))):
            problems.append(f"line {b.line}: section without content: {b.lines[0]}")
        if b.kind == "paragraph":
            if b.lines[-1].endswith(":") and (nxt is None or nxt.kind not in ("table", "list", "figure", "code")):
                problems.append(f"line {b.line}: paragraph ends with ':' but nothing is listed after it: "
                                f"{_excerpt(' '.join(b.lines))}")
            if nxt is not None and nxt.kind in ("table", "list"):
                problems += _block_list(b, nxt)
        for line, unit in _prose(b):
            for sentence in sentences(unit):
                if not _starts_well(sentence):
                    problems.append(f"line {line}: sentence starts in lower case: {_excerpt(sentence)}")
                problems += _agreement(line, sentence)
                problems += _inline_list(line, sentence)
    return problems
