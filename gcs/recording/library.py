"""The dive library: the recordings folder as a list of dives with ids, summaries and files.

A dive's id is its file name without ``.mcap`` (``dive-20250601-101500``), restricted to letters,
digits, ``-`` and ``_`` so that an id can never name a path outside the folder. Facts about a
file are cached by (size, mtime) and come from the file's check (:func:`gcs.recording.scan.inspect`),
so listing a folder of long dives stays cheap. The dive being recorded is listed from the
recorder's live summary.

Every file is checked when it is first listed or opened (:func:`gcs.recording.scan.inspect`:
the footer's summary CRC, the data section's CRC, the chunk index against the chunks), and its
``state`` says what it is: ``complete``, ``recovered`` (salvaged: ``recovery.report`` says what
was kept and lost), ``damaged`` (``damage`` names the unreadable regions or the reason), or
``recording``. Files with no dive in them at all live in ``quarantine/`` with a note and are
listed once, as damaged, with the reason.

Each row also says whether the dive is ``short`` (armed at the surface for a moment:
:func:`gcs.recording.summary.is_short`, from the dive's summary) and carries the researcher's
``note`` on it, kept in a side file (:mod:`gcs.recording.dive_notes`).
"""

from __future__ import annotations

import json
import logging
import os
import re
import stat
from pathlib import Path

from gcs.recording import dive_notes, schemas
from gcs.recording.recovery import QUARANTINE, FileInUse, SalvageFailed, Unsalvageable, note_path, salvage
from gcs.recording.scan import FileCheck, inspect
from gcs.recording.summary import SUMMARY_VERSION, SummaryBuilder, bucket_profile, is_short
from sim.errors import RangeError

log = logging.getLogger(__name__)

ID_RE = re.compile(r"[A-Za-z0-9_-]{1,100}")
PROFILE_RANGE = (2, 1000)


class InvalidId(RangeError):
    def __init__(self, value):
        super().__init__("id", value, "letters, digits, '-' and '_' (1 to 100)",
                         f"id = {value!r} is not a dive id: use letters, digits, '-' and '_' (1 to 100)")


class UnknownDive(LookupError):
    pass


class DiveBusy(RuntimeError):
    """The dive cannot be used that way now (being recorded, or its file holds no dive)."""


def default_folder() -> Path:
    """``recordings`` in the user's data directory (``~/.local/share/l2rov-gcs/recordings`` on
    Linux, following ``XDG_DATA_HOME``)."""
    import platformdirs

    return platformdirs.user_data_path("l2rov-gcs") / "recordings"


def regular_file(p: Path) -> bool:
    """A regular file itself, not a symbolic link to one (``os.lstat``), nor a device or a pipe."""
    try:
        return stat.S_ISREG(os.lstat(p).st_mode)
    except OSError:
        return False


def check_id(value: str) -> str:
    if not isinstance(value, str) or not ID_RE.fullmatch(value):
        raise InvalidId(value)
    return value


def summarize_file(path: Path, check: FileCheck | None = None) -> dict:
    """Summary computed from every message that reads (files without a stored one)."""
    from gcs.recording.reader import iter_messages

    builder = SummaryBuilder()
    for topic, data in iter_messages(path, check or inspect(path)):
        try:
            builder.add(topic, json.loads(data))
        except ValueError:
            continue
    return builder.result()


class DiveLibrary:
    def __init__(self, folder: Path | str, recorder=None):
        self.folder = Path(folder)
        self.recorder = recorder
        self._cache: dict[str, tuple[tuple[int, int], dict]] = {}

    # --- files ---------------------------------------------------------------------------------
    def path(self, rid: str) -> Path:
        """The file of dive ``rid``; InvalidId for a malformed id, UnknownDive if absent. A dive
        that holds nothing is its quarantined file. Only regular files directly in the folder
        (or its quarantine) count: a symbolic link named like a dive, whatever it points at,
        is no dive (it could lead out of the folder)."""
        p = self.folder / f"{check_id(rid)}.mcap"
        if regular_file(p):
            return p
        note = self._note(rid)
        if note is not None:
            q = self.folder / str(note.get("file", ""))
            if q.parent == self.folder / QUARANTINE and regular_file(q):
                return q
        raise UnknownDive(rid)

    def _note(self, rid: str) -> dict | None:
        """The quarantine note of a dive with nothing in it, or None."""
        try:
            return json.loads(note_path(self.folder / f"{rid}.mcap").read_text())
        except (OSError, ValueError):
            return None

    def _quarantined(self) -> list[str]:
        try:
            ids = [p.stem for p in (self.folder / QUARANTINE).glob("*.json") if ID_RE.fullmatch(p.stem)]
        except OSError:
            return []
        return [rid for rid in ids if not (self.folder / f"{rid}.mcap").exists()]

    def _files(self) -> list[Path]:
        try:
            return [p for p in self.folder.iterdir()
                    if p.suffix == ".mcap" and ID_RE.fullmatch(p.stem) and regular_file(p)]
        except OSError:
            return []

    def active_id(self) -> str | None:
        return self.recorder.active_id if self.recorder is not None else None

    def recover_all(self) -> list[str]:
        """Salvage every file cut short or damaged that nobody is writing (into a new file, the
        original kept in quarantine/), and quarantine files with no dive in them; returns the
        ids of the dives salvaged."""
        done = []
        for p in list(self.folder.glob("*.mcap.recovering")) + list(self.folder.glob("*.mcap.compacting")):
            p.unlink(missing_ok=True)  # a rewrite interrupted by a crash: the original is intact
        for p in sorted(self._files()):
            if p.stem == self.active_id():
                continue
            try:
                # at start-up only the cheap checks (CRCs where the file has them, the index):
                # an old file's chunks are each checked when it is first listed or opened
                if inspect(p, verify_chunks=False).state == "complete":
                    continue
                salvage(p)
                done.append(p.stem)
            except FileInUse:
                log.info("not recovering %s: another process is writing it", p.name)
            except Unsalvageable:
                pass  # moved to quarantine/ and logged once, by quarantine()
            except SalvageFailed as exc:
                log.warning("%s", exc)  # one line: the reason is the disk, not a defect
            except Exception:
                log.exception("could not recover %s", p.name)
            self._cache.pop(p.stem, None)
        return done

    # --- facts ---------------------------------------------------------------------------------
    def check(self, p: Path) -> FileCheck:
        """The file's check, cached with its facts by size and mtime."""
        return self._facts(p)["check"]

    def _facts(self, p: Path) -> dict:
        """State, metadata and summary of a file, cached by size and mtime."""
        st = p.stat()
        key = (st.st_size, st.st_mtime_ns)
        hit = self._cache.get(p.stem)
        if hit is not None and hit[0] == key:
            return hit[1]
        check = inspect(p)
        summary = check.metadata.get(schemas.META_SUMMARY)
        if check.state in ("complete", "damaged") and (
                not summary or summary.get("version") != SUMMARY_VERSION or check.state == "damaged"):
            summary = summarize_file(p, check)  # a damaged file's stored summary counts what is lost
        recovery = check.metadata.get(schemas.META_RECOVERY)
        state = {"complete": "recovered" if recovery else "complete"}.get(check.state, "damaged")
        if check.state == "unreadable":
            damage = [check.reason]
        elif check.state != "complete":
            damage = [g.text() for g in check.gaps] or [check.reason]
        else:
            damage = []
        facts = {"dive": check.metadata.get(schemas.META_DIVE, {}), "recovery": recovery,
                 "summary": summary or {}, "channels": check.message_counts, "size": st.st_size,
                 "state": state, "damage": damage, "check": check}
        self._cache[p.stem] = (key, facts)
        return facts

    def entry(self, p: Path) -> dict:
        """The list row of one file."""
        rid = p.stem
        size = p.stat().st_size
        row = {"id": rid, "start": None, "duration_s": None, "max_depth_m": None, "size_bytes": size,
               "recovered": False, "active": rid == self.active_id(), "complete": True, "vehicle": None,
               "state": "complete", "damage": [], "readable": False, "missions": [], "short": False,
               "note": dive_notes.read(self.folder, rid)}
        if row["active"]:
            live = self.recorder.live_summary() or {}
            meta = self.recorder.live_meta()
            row.update(complete=False, state="recording", duration_s=live.get("duration_s"),
                       max_depth_m=live.get("max_depth_m"), start=meta.get("start"), vehicle=meta.get("vehicle"),
                       missions=live.get("missions", []))
            return row
        try:
            f = self._facts(p)
        except OSError as exc:
            row.update(complete=False, state="damaged", damage=[f"the file cannot be read: {exc.strerror or exc}"])
            return row
        s, d = f["summary"], f["dive"]
        row.update(start=d.get("start"), duration_s=s.get("duration_s"), max_depth_m=s.get("max_depth_m"),
                   recovered=bool(f["recovery"]), vehicle=d.get("vehicle"), size_bytes=f["size"],
                   state=f["state"], damage=f["damage"], complete=f["state"] in ("complete", "recovered"),
                   readable=f["check"].state in ("complete", "damaged") and bool(f["check"].chunks),
                   missions=s.get("missions", []),
                   # a damaged dive is never folded away: what is wrong with it must be seen
                   short=f["state"] in ("complete", "recovered") and is_short(s))
        return row

    def _quarantine_entry(self, rid: str) -> dict:
        note = self._note(rid) or {}
        p = self.folder / note.get("file", "")
        size = p.stat().st_size if p.is_file() else note.get("original_bytes")
        return {"id": rid, "start": None, "duration_s": None, "max_depth_m": None, "size_bytes": size,
                "recovered": False, "active": False, "complete": False, "vehicle": None, "state": "damaged",
                "readable": False, "short": False, "note": dive_notes.read(self.folder, rid),
                "damage": [f"{note.get('reason')}: nothing in it can be salvaged (kept as {note.get('file')})"]}

    def list(self) -> list[dict]:
        rows = [self.entry(p) for p in self._files()] + [self._quarantine_entry(r) for r in self._quarantined()]
        # newest first; the dive being recorded is the newest of all
        rows.sort(key=lambda r: (r["active"], r["start"] or "", r["id"]), reverse=True)
        return rows

    def details(self, rid: str) -> dict:
        p = self.path(rid)
        if p.parent.name == QUARANTINE:
            return {**self._quarantine_entry(rid), "metadata": None, "recovery": None, "summary": None,
                    "channels": None}
        row = self.entry(p)
        if row["active"]:
            live = self.recorder.live_summary() or {}
            live.pop("profile", None)
            return {**row, "metadata": None, "recovery": None, "summary": live, "channels": live.get("messages")}
        f = self._facts(p)
        summary = {k: v for k, v in f["summary"].items() if k != "profile"}
        return {**row, "metadata": f["dive"], "recovery": f["recovery"], "summary": summary,
                "channels": f["channels"]}

    def profile(self, rid: str, points: int) -> dict:
        lo, hi = PROFILE_RANGE
        if isinstance(points, bool) or not isinstance(points, int) or not lo <= points <= hi:
            raise RangeError("points", points, f"[{lo}, {hi}]")
        p = self.path(rid)
        if rid == self.active_id():
            prof = (self.recorder.live_summary() or {}).get("profile")
        else:
            prof = self.complete_facts(p)["summary"].get("profile")
        prof = prof or {"time_s": [], "depth_m": [], "max_depth_m": []}
        out = bucket_profile(prof["time_s"], prof["depth_m"], prof["max_depth_m"], points)
        return {"id": rid, "points": len(out["time_s"]), **out}

    def complete_facts(self, p: Path) -> dict:
        """Facts of a file that holds a readable dive (replay, export); DiveBusy otherwise. A
        damaged one is usable: readers skip what does not read and say so."""
        if p.stem == self.active_id():
            raise DiveBusy(f"dive {p.stem} is being recorded; it can be used once it is disarmed")
        if p.parent.name == QUARANTINE:
            raise DiveBusy(f"dive {p.stem} is damaged beyond salvage: {self._quarantine_entry(p.stem)['damage'][0]}")
        f = self._facts(p)
        if f["check"].state == "incomplete":
            raise DiveBusy(f"dive {p.stem} was cut short and is salvaged when the station next starts "
                           "(its writer still holds it)")
        if not f["check"].chunks:
            raise DiveBusy(f"dive {p.stem} holds no readable data: {'; '.join(f['damage'])}")
        return f

    def delete(self, rid: str) -> None:
        p = self.path(rid)
        if rid == self.active_id():
            raise DiveBusy(f"dive {rid} is being recorded; disarm before deleting it")
        p.unlink()
        if p.parent.name == QUARANTINE:
            note_path(self.folder / f"{rid}.mcap").unlink(missing_ok=True)
        dive_notes.remove(self.folder, rid)
        self._cache.pop(rid, None)

    # --- notes ---------------------------------------------------------------------------------
    def note(self, rid: str) -> dict | None:
        """The note on dive ``rid`` (InvalidId, UnknownDive as :meth:`path`), or None."""
        self.path(rid)
        return dive_notes.read(self.folder, rid)

    def set_note(self, rid: str, text: str, by: str) -> dict | None:
        """Write (or with an empty text remove) the note on dive ``rid``, any dive the folder
        lists, the one being recorded included: the MCAP file is not touched."""
        self.path(rid)
        return dive_notes.write(self.folder, rid, text, by)
