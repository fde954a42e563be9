"""Salvage: a dive file cut short or damaged rebuilt into a new, whole one; the original is kept.

A file cut short (kill -9, power cut, disk full) has no summary section and no footer; a file
damaged on disk has bytes that no longer read. :func:`salvage` walks the file with
:mod:`gcs.recording.scan`, which steps over damage and finds every whole chunk after it, and
writes every schema, channel, message and the dive metadata it finds into a new file with the
mcap library's writer (64 KiB chunks, full indexes, statistics, data and summary CRCs), adding
the dive's summary recomputed from what was kept and a ``recovery`` metadata record: what was
kept and what was lost ("412 of 416 messages; t = 10.2–10.5 s unreadable"), and where the
original is.

The station never destroys a dive file: the original is first hard-linked (or copied) into the
``quarantine`` folder of the recordings folder, and only then does the new file take its name
(``os.replace`` after fsync), so at every instant the original bytes are reachable under some
name and a crash leaves at worst a ``.recovering`` file, removed on the next start. A file with
no dive in it at all (empty, foreign, nothing readable) is moved into the quarantine folder with
a ``.json`` note saying why: the dive list shows it once as damaged, and no start tries again.

:func:`compact` is the same rewrite for a dive that ended normally: its 0.25 s crash-safety
chunks become larger ones (a one-hour dive's index goes from 14,400 entries to a few hundred), once,
after a check that the new file holds every message of the old.

A file another process is still writing holds an exclusive ``flock`` (see
:class:`gcs.recording.writer.DiveFile`) and is skipped.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import json
import logging
import mmap
import os
import shutil
import sys
from pathlib import Path

from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

from gcs.recording import schemas
from gcs.recording.scan import FileCheck, inspect_buffer, walk
from gcs.recording.summary import SummaryBuilder

log = logging.getLogger(__name__)

QUARANTINE = "quarantine"
#: Chunk size of rewritten files: small enough that a seek decodes little (the mcap library
#: parses a chunk's records in Python, about 40 us each), large enough that a one-hour dive's
#: index stays a few hundred entries (``gcs bench recording``).
CHUNK_BYTES = 64 * 1024


class FileInUse(RuntimeError):
    """Another writer holds the file's lock."""


class Unsalvageable(ValueError):
    """No dive in the file at all; it was moved into the quarantine folder."""


class SalvageFailed(OSError):
    """The salvage could not be written (a full disk): the file is left as it was, and nothing
    of the attempt remains."""


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat().replace("+00:00", "Z")


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def note_path(path: Path) -> Path:
    """The quarantine note of the dive file ``path`` (why it could not be salvaged)."""
    return path.parent / QUARANTINE / f"{path.stem}.json"


def _keep_original(path: Path) -> tuple[Path, bool]:
    """The original's bytes under ``quarantine/`` (a hard link: no copy, no window without it),
    and whether this call put them there. A copy that fails (a full disk) leaves nothing."""
    q = path.parent / QUARANTINE
    q.mkdir(exist_ok=True)
    for n in range(1, 1000):
        target = q / (path.name if n == 1 else f"{path.stem}-{n}{path.suffix}")
        if target.exists():
            if os.path.samefile(target, path):
                return target, False
            continue
        try:
            os.link(path, target)
        except OSError:
            try:
                shutil.copy2(path, target)
            except OSError:
                target.unlink(missing_ok=True)
                raise
        _fsync_dir(q)
        return target, True
    raise OSError(f"no free name in {q} for {path.name}")


def _rewrite(buf, dst, library: str, extra_metadata: dict[str, dict]) -> tuple[int, int]:
    """Every message, schema, channel and dive metadata ``buf`` holds, written to ``dst`` as a
    whole MCAP file. Returns (messages written, chunks read)."""
    w = Writer(dst, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD, enable_data_crcs=True)
    w.start(profile="", library=library)
    file_schemas: dict[int, Schema] = {}
    file_channels: dict[int, Channel] = {}
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    by_topic: dict[int, str] = {}
    fallback = {i + 1: topic for i, topic in enumerate(schemas.SCHEMAS)}
    summary = SummaryBuilder()
    messages = chunks = 0

    def channel_for(cid: int) -> int | None:
        if cid in channel_ids:
            return channel_ids[cid]
        ch = file_channels.get(cid)
        if ch is not None:
            sc = file_schemas.get(ch.schema_id)
            sid = 0
            if sc is not None:
                if sc.id not in schema_ids:
                    schema_ids[sc.id] = w.register_schema(sc.name, sc.encoding, sc.data)
                sid = schema_ids[sc.id]
            channel_ids[cid] = w.register_channel(ch.topic, ch.message_encoding, sid, ch.metadata)
            by_topic[cid] = ch.topic
        elif cid in fallback:  # its definition was in a chunk that is lost: this writer's layout
            topic = fallback[cid]
            sc = schemas.SCHEMAS[topic]
            sid = w.register_schema(sc["title"], "jsonschema", schemas.encode(sc))
            channel_ids[cid] = w.register_channel(topic, "json", sid)
            by_topic[cid] = topic
        else:
            return None
        return channel_ids[cid]

    def take(rec) -> None:
        nonlocal messages
        if isinstance(rec, Schema):
            file_schemas.setdefault(rec.id, rec)
        elif isinstance(rec, Channel):
            file_channels.setdefault(rec.id, rec)
        elif isinstance(rec, Message):
            out = channel_for(rec.channel_id)
            if out is None:
                return
            w.add_message(out, rec.log_time, rec.data, rec.publish_time, rec.sequence)
            messages += 1
            try:
                summary.add(by_topic[rec.channel_id], json.loads(rec.data))
            except ValueError:
                pass

    for event in walk(buf):
        kind = event[0]
        if kind in ("schema", "channel"):
            take(event[1])
        elif kind == "metadata" and event[1].name not in (schemas.META_SUMMARY, schemas.META_RECOVERY):
            w.add_metadata(event[1].name, event[1].metadata)
        elif kind == "chunk":
            chunks += 1
            for rec in event[2]:
                take(rec)
    w.add_metadata(schemas.META_SUMMARY, schemas.meta_encode(summary.result()))
    for name, values in extra_metadata.items():
        w.add_metadata(name, schemas.meta_encode(values))
    w.finish()
    return messages, chunks


@contextlib.contextmanager
def _locked(path: Path):
    """The file open and mapped, with its writer's lock taken (FileInUse if someone holds it)."""
    with open(path, "rb") as src:
        try:
            fcntl.flock(src.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FileInUse(f"{path.name} is being written by another process") from None
        size = os.fstat(src.fileno()).st_size
        buf = mmap.mmap(src.fileno(), 0, access=mmap.ACCESS_READ) if size else b""
        try:
            yield buf
        finally:
            if isinstance(buf, mmap.mmap):
                buf.close()


def quarantine(path: Path, check: FileCheck) -> dict:
    """Move a file with no dive in it into the quarantine folder, with a note saying why."""
    note = {"id": path.stem, "state": "damaged", "salvaged": False, "reason": check.reason,
            "quarantined_at": _now(), "original_bytes": path.stat().st_size,
            "file": f"{QUARANTINE}/{path.name}"}
    kept, _ = _keep_original(path)
    note["file"] = f"{QUARANTINE}/{kept.name}"
    tmp = note_path(path).with_suffix(".json.tmp")
    tmp.write_text(json.dumps(note, indent=1))
    os.replace(tmp, note_path(path))
    path.unlink()  # its bytes live on under quarantine/
    _fsync_dir(path.parent)
    log.warning("%s holds no dive (%s): moved to %s", path.name, check.reason, note["file"])
    return note


def salvage(path: Path) -> dict:
    """Rebuild ``path`` into a new whole file, the original kept in ``quarantine/``. Returns
    the ``recovery`` metadata written into the new file; Unsalvageable (after quarantining it)
    when there is no dive in it."""
    path = Path(path)
    tmp = path.with_name(path.name + ".recovering")
    with _locked(path) as buf:
        check = inspect_buffer(buf)
        if check.state == "unreadable":
            note = quarantine(path, check)
            raise Unsalvageable(f"{path.name}: {note['reason']}; kept as {note['file']}")
        kept_as, kept_now = _keep_original(path)
        recovery = {
            "recovered": True, "recovered_at": _now(), "original_bytes": len(buf),
            "original": f"{QUARANTINE}/{kept_as.name}", "why": check.reason,
            "messages": check.messages, "messages_expected": check.messages_expected,
            "chunks": len(check.chunks), "gaps": [g.to_json() for g in check.gaps],
            "report": check.summary_text(),
        }
        try:
            with open(tmp, "wb") as dst:
                messages, _ = _rewrite(buf, dst, "l2rov-gcs recovery", {schemas.META_RECOVERY: recovery})
                dst.flush()
                os.fsync(dst.fileno())
            os.replace(tmp, path)
        except OSError as exc:  # a full disk: as it was before, to be salvaged at the next start
            tmp.unlink(missing_ok=True)
            if kept_now:
                kept_as.unlink(missing_ok=True)
            raise SalvageFailed(f"{path.name} could not be salvaged ({exc.strerror or exc}): left as it "
                                "is, to be salvaged at the next start") from None
    _fsync_dir(path.parent)
    log.warning("recovered %s into a new file: %s (original kept as %s)", path.name, recovery["report"],
                recovery["original"])
    return recovery


def compact(path: Path) -> bool:
    """Rewrite a whole dive file into large chunks (fast to open). False, and the file left as
    it is, unless it checks out whole and the rewrite holds every one of its messages."""
    path = Path(path)
    tmp = path.with_name(path.name + ".compacting")
    try:
        inode = os.stat(path).st_ino
        with _locked(path) as buf:
            check = inspect_buffer(buf)
            if check.state != "complete":
                return False
            with open(tmp, "wb") as dst:
                messages, _ = _rewrite(buf, dst, "l2rov-gcs", {})
                dst.flush()
                os.fsync(dst.fileno())
            with open(tmp, "rb") as f:
                again = inspect_buffer(f.read())
            if again.state != "complete" or messages != check.messages or again.messages != check.messages:
                tmp.unlink(missing_ok=True)
                log.error("compacting %s: the rewrite does not hold every message; kept as it is", path.name)
                return False
            try:
                same = os.stat(path).st_ino == inode
            except FileNotFoundError:
                same = False
            if not same:  # deleted (or replaced) meanwhile: the rewrite must not bring it back
                tmp.unlink(missing_ok=True)
                return False
            os.replace(tmp, path)
    except FileInUse:
        return False
    _fsync_dir(path.parent)
    return True


def main(argv: list[str]) -> int:
    """``python -m gcs.recording.recovery compact FILE``: what the recorder runs when a dive
    ends, at a lower priority than the station. Exit 0: compacted; 1: left as it is."""
    if len(argv) != 2 or argv[0] != "compact":
        print("usage: python -m gcs.recording.recovery compact FILE", file=sys.stderr)
        return 2
    with contextlib.suppress(OSError):
        os.nice(10)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    return 0 if compact(Path(argv[1])) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
