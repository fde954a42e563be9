"""The dive library: the recordings folder as a list of dives with ids, summaries and files.

A dive's id is its file name without ``.mcap`` (``dive-20250601-101500``), restricted to letters,
digits, ``-`` and ``_`` so that an id can never name a path outside the folder. Facts about a
file are cached by (size, mtime) and read from the summary section only (:func:`read_info`),
so listing a folder of long dives stays cheap. The dive being recorded is listed from the
recorder's live summary.
"""

from __future__ import annotations

import json
import logging
import re
from pathlib import Path

from mcap.reader import make_reader

from gcs.recording import schemas
from gcs.recording.reader import IncompleteFile, is_complete, read_info
from gcs.recording.recovery import FileInUse, recover
from gcs.recording.summary import SUMMARY_VERSION, SummaryBuilder, bucket_profile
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
    """The dive cannot be used that way now (being recorded, or its file is incomplete)."""


def default_folder() -> Path:
    """``recordings`` in the user's data directory (``~/.local/share/l2rov-gcs/recordings`` on
    Linux, following ``XDG_DATA_HOME``)."""
    import platformdirs

    return platformdirs.user_data_path("l2rov-gcs") / "recordings"


def check_id(value: str) -> str:
    if not isinstance(value, str) or not ID_RE.fullmatch(value):
        raise InvalidId(value)
    return value


def summarize_file(path: Path) -> dict:
    """Summary computed from every message of a complete file (files without a stored one)."""
    builder = SummaryBuilder()
    with open(path, "rb") as f:
        for _, channel, m in make_reader(f).iter_messages():
            try:
                builder.add(channel.topic, json.loads(m.data))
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
        """The file of dive ``rid``; InvalidId for a malformed id, UnknownDive if absent."""
        p = self.folder / f"{check_id(rid)}.mcap"
        if not p.is_file():
            raise UnknownDive(rid)
        return p

    def _files(self) -> list[Path]:
        try:
            return [p for p in self.folder.iterdir()
                    if p.suffix == ".mcap" and p.is_file() and ID_RE.fullmatch(p.stem)]
        except OSError:
            return []

    def active_id(self) -> str | None:
        return self.recorder.active_id if self.recorder is not None else None

    def recover_all(self) -> list[str]:
        """Rebuild every incomplete file not being written by someone; returns their ids."""
        done = []
        for p in self.folder.glob("*.mcap.recovering"):
            p.unlink(missing_ok=True)  # a recovery interrupted by a crash: the original is intact
        for p in sorted(self._files()):
            if p.stem == self.active_id() or is_complete(p):
                continue
            try:
                recover(p)
                done.append(p.stem)
            except FileInUse:
                log.info("not recovering %s: another process is writing it", p.name)
            except Exception:
                log.exception("could not recover %s", p.name)
        return done

    # --- facts ---------------------------------------------------------------------------------
    def _facts(self, p: Path) -> dict:
        """Metadata and summary of a complete file, cached by size and mtime."""
        st = p.stat()
        key = (st.st_size, st.st_mtime_ns)
        hit = self._cache.get(p.stem)
        if hit is not None and hit[0] == key:
            return hit[1]
        info = read_info(p)
        summary = info.metadata.get(schemas.META_SUMMARY)
        if not summary or summary.get("version") != SUMMARY_VERSION:
            summary = summarize_file(p)
        facts = {"dive": info.metadata.get(schemas.META_DIVE, {}),
                 "recovery": info.metadata.get(schemas.META_RECOVERY),
                 "summary": summary, "channels": info.message_counts, "size": st.st_size}
        self._cache[p.stem] = (key, facts)
        return facts

    def entry(self, p: Path) -> dict:
        """The list row of one file."""
        rid = p.stem
        size = p.stat().st_size
        row = {"id": rid, "start": None, "duration_s": None, "max_depth_m": None, "size_bytes": size,
               "recovered": False, "active": rid == self.active_id(), "complete": True, "vehicle": None,
               "missions": []}
        if row["active"]:
            live = self.recorder.live_summary() or {}
            row.update(complete=False, duration_s=live.get("duration_s"), max_depth_m=live.get("max_depth_m"),
                       missions=live.get("missions", []))
            return row
        try:
            f = self._facts(p)
        except (IncompleteFile, OSError, ValueError) as exc:
            log.debug("%s: %s", p.name, exc)
            row["complete"] = False
            return row
        s, d = f["summary"], f["dive"]
        row.update(start=d.get("start"), duration_s=s.get("duration_s"), max_depth_m=s.get("max_depth_m"),
                   recovered=bool(f["recovery"]), vehicle=d.get("vehicle"), size_bytes=f["size"],
                   missions=s.get("missions", []))
        return row

    def list(self) -> list[dict]:
        rows = [self.entry(p) for p in self._files()]
        rows.sort(key=lambda r: (r["start"] or "", r["id"]), reverse=True)
        return rows

    def details(self, rid: str) -> dict:
        p = self.path(rid)
        row = self.entry(p)
        if row["active"]:
            live = self.recorder.live_summary() or {}
            live.pop("profile", None)
            return {**row, "metadata": None, "recovery": None, "summary": live, "channels": live.get("messages")}
        if not row["complete"]:
            return {**row, "metadata": None, "recovery": None, "summary": None, "channels": None}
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
        """Facts of a file that must be complete (replay, export); DiveBusy otherwise."""
        if p.stem == self.active_id():
            raise DiveBusy(f"dive {p.stem} is being recorded; it can be used once it is disarmed")
        try:
            return self._facts(p)
        except IncompleteFile:
            raise DiveBusy(f"dive {p.stem} is incomplete; it is recovered on the next start") from None

    def delete(self, rid: str) -> None:
        p = self.path(rid)
        if rid == self.active_id():
            raise DiveBusy(f"dive {rid} is being recorded; disarm before deleting it")
        p.unlink()
        self._cache.pop(rid, None)
