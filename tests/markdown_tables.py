"""A reader of Markdown tables for the tests: every table of a page, as header and rows of cells.

It is written apart from :mod:`tadmp.eval.markdown` (which writes the tables) so that a defect in
the writer cannot hide itself: cells split at every ``|`` that is not escaped, as a Markdown
renderer splits them.
"""

import re

_RULE = re.compile(r"^\|(\s*:?-+:?\s*\|)+$")
_SPLIT = re.compile(r"(?<!\\)\|")


def cells(line):
    """The cells of one table line (``| a | b |`` -> ``['a', 'b']``)."""
    parts = _SPLIT.split(line.strip())
    return [p.strip() for p in parts[1:-1]]


def tables(text):
    """Every table of ``text``: a list of (line number of the header, header cells, rows)."""
    lines = text.splitlines()
    out, i = [], 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and _RULE.match(lines[i + 1].strip()):
            header, rows, j = cells(lines[i]), [], i + 2
            while j < len(lines) and lines[j].startswith("|"):
                rows.append(cells(lines[j]))
                j += 1
            out.append((i + 1, header, rows))
            i = j
        else:
            i += 1
    return out


def ragged(text):
    """The rows whose cell count differs from their table's header: (line, header, row)."""
    return [(n, h, r) for n, h, rows in tables(text) for r in rows if len(r) != len(h)]
