"""A researcher's note on a dive, kept in a side file next to the dive's MCAP file.

The MCAP file is the recorder's: written once, compacted once, salvaged into a new file with the
original quarantined, never edited in place (docs/dive-files.md). A note is written by people,
at any time and as often as they like, so it lives beside the file as ``<id>.note.json``
(``{"text", "updated", "by"}``), written to a temporary name, fsynced and renamed over the old
one, so a crash leaves the old note or the new one, never half of either. The dive list takes
only ``*.mcap`` files and salvage only touches ``*.mcap`` and its own temporary names, so a
note is never mistaken for a dive, salvaged or quarantined; deleting a dive deletes its note.

This is not the quarantine's note (``quarantine/<id>.json``, :func:`gcs.recording.recovery.note_path`),
which says why a file holding no dive was set aside.

A note is text of at most :data:`MAX_CHARS` characters (code points, as Python and the
dashboard count them), valid Unicode (no lone surrogate: JSON can carry ``"\\ud800"``, UTF-8
cannot), without control characters other than tab and line breaks. An empty text removes it.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import stat
import unicodedata
from pathlib import Path

from gcs.recording.recovery import _fsync_dir as fsync_dir  # the salvage's own: one way to make a rename last
from sim.errors import RangeError

SUFFIX = ".note.json"
MAX_CHARS = 2000
#: the control characters a note may hold (everything else of Unicode category Cc is refused)
ALLOWED_CONTROLS = frozenset("\t\n\r")


def note_file(folder: Path, rid: str) -> Path:
    """The side file of dive ``rid`` (an id already checked by :func:`gcs.recording.library.check_id`)."""
    return folder / f"{rid}{SUFFIX}"


def check_text(text: object) -> str:
    """``text`` if it can be a note; RangeError naming ``text``, the value and the range."""
    if not isinstance(text, str):
        raise RangeError("text", text, "a string", f"text = {text!r} is not a string")
    n = len(text)
    if n > MAX_CHARS:
        allowed = f"at most {MAX_CHARS} characters"
        raise RangeError("text", f"{n} characters", allowed, f"text is {n} characters long: a note holds {allowed}")
    for i, ch in enumerate(text):
        if 0xD800 <= ord(ch) <= 0xDFFF:
            allowed = "valid UTF-8 text"
            raise RangeError("text", f"U+{ord(ch):04X} at character {i}", allowed,
                             f"text has a lone surrogate U+{ord(ch):04X} at character {i}: a note is {allowed} "
                             "(send the character itself, or its whole surrogate pair)")
        if ch not in ALLOWED_CONTROLS and unicodedata.category(ch) == "Cc":
            allowed = "printable text, tabs and line breaks"
            raise RangeError("text", f"U+{ord(ch):04X} at character {i}", allowed,
                             f"text has the control character U+{ord(ch):04X} at character {i}: a note holds {allowed}")
    return text


def read(folder: Path, rid: str) -> dict | None:
    """The note of dive ``rid`` (``{"text", "updated", "by"}``), or None when it has none. A side
    file that does not read as a note (edited by hand, say) counts as none rather than failing
    the dive list."""
    path = note_file(folder, rid)
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None  # a link named like a note is none: the folder never leads out of itself
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("text"), str):
        return None
    return {"text": data["text"], "updated": data.get("updated"), "by": data.get("by")}


def write(folder: Path, rid: str, text: str, by: str) -> dict | None:
    """Store ``text`` as the note of dive ``rid`` (checked first: nothing changes when it is
    refused) and return it; an empty text removes the note and returns None."""
    check_text(text)
    path = note_file(folder, rid)
    if text == "":
        path.unlink(missing_ok=True)
        fsync_dir(folder)
        return None
    note = {"text": text, "updated": dt.datetime.now(dt.UTC).isoformat(timespec="seconds").replace("+00:00", "Z"),
            "by": by}
    tmp = path.with_name(path.name + ".writing")
    tmp.unlink(missing_ok=True)  # a left-over (or a link put there): never written through
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
    with open(fd, "w", encoding="utf-8") as f:
        json.dump(note, f, ensure_ascii=False)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)  # replaces a link named like the note, never what it points at
    fsync_dir(folder)
    return note


def remove(folder: Path, rid: str) -> None:
    """The note goes with its dive."""
    note_file(folder, rid).unlink(missing_ok=True)
