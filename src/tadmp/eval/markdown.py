"""Markdown tables whose header and rows come from one list of columns.

Every generated table (``report.md`` of ``tadmp evaluate``, ``summary.md`` of ``tadmp demo``) is
built here, so a row can never hold more or fewer cells than its header names.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["cell", "table"]


def cell(value: object) -> str:
    """One cell's text: a ``|`` inside it is escaped, so it does not split the cell (``|F|``)."""
    return str(value).replace("|", "\\|")


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    """The lines of a Markdown table: the header, its rule, one line per row.

    Raises ``ValueError`` naming the row when a row holds another number of cells than
    ``header`` names.
    """
    n = len(header)
    out = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "---|" * n]
    for i, row in enumerate(rows):
        if len(row) != n:
            raise ValueError(
                f"row {i} of the table {list(header)} has {len(row)} cells for {n} columns: "
                f"{list(row)}"
            )
        out.append("| " + " | ".join(cell(v) for v in row) + " |")
    return out
