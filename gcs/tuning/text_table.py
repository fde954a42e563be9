"""Plain-text tables of the command lines (`gcs tune`): columns sized to what they hold.

Fixed widths run a long header into its neighbour (``ss_errtime_saturated``) or a long value
into the next one; here every column is as wide as its widest cell and two spaces apart, so a
reader, or ``awk``, always finds each value under its header.
"""

from __future__ import annotations

from collections.abc import Sequence

GAP = "  "


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """The lines of a table: the first column (the row's name) aligned left, the others (values)
    right, under their header; every row as many cells as the header."""
    for r in rows:
        if len(r) != len(header):
            raise ValueError(f"a row of {len(r)} cells under a header of {len(header)}: {list(r)}")
    widths = [max(len(c) for c in col) for col in zip(header, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        first, *rest = cells
        return GAP.join([first.ljust(widths[0]), *(c.rjust(w) for c, w in zip(rest, widths[1:], strict=True))])

    return [line(header), *(line(r) for r in rows)]
