"""Telemetry as CSV: one row per tick, columns in the order of :data:`gcs.shared.telemetry.FIELDS`.

The header names carry units (``depth_m [m]``; unitless fields such as ``seq`` go bare), and an
array field becomes one column per element (``thrust_n_0 [N]`` ... ``thrust_n_5 [N]``).
Floats are written with ``repr``, the shortest text that reads back to the same double, so the
file round-trips exactly; booleans are 1/0 (plottable in a spreadsheet); a value that was not
finite when recorded is an empty cell.

A dive that is damaged, or was salvaged from a damaged file, starts with ``#`` comment lines
naming what is missing (pandas reads it with ``comment="#"``), so an export never passes for a
whole dive when rows are lost.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Iterator

from gcs.recording.schemas import array_fields
from gcs.shared.telemetry import FIELDS

_ARRAYS = array_fields()


def header() -> list[str]:
    cols = []
    for name, (unit, _) in FIELDS.items():
        suffix = f" [{unit}]" if unit else ""
        if name in _ARRAYS:
            cols += [f"{name}_{i}{suffix}" for i in range(_ARRAYS[name])]
        else:
            cols.append(name + suffix)
    return cols


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def row(msg: dict) -> list[str]:
    out = []
    for name in FIELDS:
        v = msg.get(name)
        if name in _ARRAYS:
            vals = list(v) if isinstance(v, (list, tuple)) else []
            vals += [None] * (_ARRAYS[name] - len(vals))
            out += [_cell(x) for x in vals[: _ARRAYS[name]]]
        else:
            out.append(_cell(v))
    return out


def comment(text: str) -> str:
    return "# " + " ".join(text.split()) + "\n"


def damage_notes(state: str, damage: list[str], recovery: dict | None) -> list[str]:
    """The comment lines of a dive in this state (none for a whole dive)."""
    out = []
    if state == "damaged":
        out.append(comment("damaged: rows are missing where the file does not read: " + "; ".join(damage)))
    if recovery:
        report = recovery.get("report") or f"{recovery.get('messages')} messages kept"
        out.append(comment(f"recovered from a damaged or cut-short file: {report}"))
    return out


def lines(messages: Iterable[dict], batch: int = 500, notes: Iterable[str] = ()) -> Iterator[str]:
    """CSV text in pieces of ``batch`` rows, ``notes`` then the header first (for a streaming
    download)."""
    buf = io.StringIO()
    for note in notes:
        buf.write(note)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header())
    n = 0
    for msg in messages:
        w.writerow(row(msg))
        n += 1
        if n % batch == 0:
            yield buf.getvalue()
            buf.seek(0)
            buf.truncate()
    yield buf.getvalue()
