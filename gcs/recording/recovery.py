"""Recovery: a dive file cut short (kill -9, power cut, disk full) rebuilt into a complete one.

What such a file holds: the magic, the header, the dive metadata, then whole chunks (each with
its message indexes), possibly followed by the torn start of one more record. It has no summary
section and no footer, so the mcap library's seeking reader refuses it. Everything up to the
last complete, CRC-valid chunk is intact, because the writer only ever appends.

:func:`recover` reads the records in order with the library's stream reader, keeps every schema,
channel, message and metadata record up to the first one that is incomplete or corrupt, and
writes them into a new file with the library's writer (large chunks, full indexes, statistics),
adding the dive's summary and a ``recovery`` metadata record, the mark that this dive was
recovered. The new file replaces the old one atomically (``os.replace`` after fsync), so a crash
during recovery leaves the original untouched.

A file another process is still writing holds an exclusive ``flock`` (see
:class:`gcs.recording.writer.DiveFile`) and is skipped.
"""

from __future__ import annotations

import datetime as dt
import fcntl
import json
import logging
import os
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from gcs.recording import schemas
from gcs.recording.summary import SummaryBuilder

log = logging.getLogger(__name__)


class FileInUse(RuntimeError):
    """Another writer holds the file's lock."""


def _salvage(f, stats: dict):
    """Records in file order, chunks opened, until the first incomplete or corrupt one."""
    reader = StreamReader(f, emit_chunks=True, record_size_limit=1 << 30)
    try:
        for record in reader.records:
            if isinstance(record, Chunk):
                inner = breakup_chunk(record, validate_crc=True)  # all or nothing per chunk
                stats["chunks"] += 1
                yield from inner
            else:
                yield record
    except (McapError, ValueError, EOFError, OSError, MemoryError) as exc:
        stats["stopped_at"] = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    except Exception as exc:  # zstd/lz4 errors on a torn chunk, struct errors on a torn record
        stats["stopped_at"] = f"{type(exc).__name__}: {exc}"


def recover(path: Path) -> dict:
    """Rebuild ``path`` in place. Returns the ``recovery`` metadata written into it."""
    path = Path(path)
    tmp = path.with_name(path.name + ".recovering")
    original_size = path.stat().st_size
    stats = {"chunks": 0, "stopped_at": "end of file"}
    with open(path, "rb") as src:
        try:
            fcntl.flock(src.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FileInUse(f"{path.name} is being written by another process") from None
        with open(tmp, "wb") as dst:
            w = Writer(dst, compression=CompressionType.ZSTD)
            w.start(profile="", library="l2rov-gcs recovery")
            schema_ids: dict[int, int] = {}
            channel_ids: dict[int, int] = {}
            topics: dict[int, str] = {}
            summary = SummaryBuilder()
            messages = 0
            last_ns = None
            header = False
            for rec in _salvage(src, stats):
                if isinstance(rec, Header):
                    header = True
                elif isinstance(rec, Schema):
                    if rec.id not in schema_ids:
                        schema_ids[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
                elif isinstance(rec, Channel):
                    if rec.id not in channel_ids:
                        channel_ids[rec.id] = w.register_channel(
                            rec.topic, rec.message_encoding, schema_ids.get(rec.schema_id, 0), rec.metadata)
                        topics[rec.id] = rec.topic
                elif isinstance(rec, Message):
                    if rec.channel_id not in channel_ids:
                        continue
                    w.add_message(channel_ids[rec.channel_id], rec.log_time, rec.data, rec.publish_time,
                                  rec.sequence)
                    messages += 1
                    last_ns = rec.log_time if last_ns is None else max(last_ns, rec.log_time)
                    try:
                        summary.add(topics[rec.channel_id], json.loads(rec.data))
                    except ValueError:
                        pass
                elif isinstance(rec, Metadata) and rec.name not in (schemas.META_SUMMARY, schemas.META_RECOVERY):
                    w.add_metadata(rec.name, rec.metadata)
            if not header:
                dst.close()
                tmp.unlink(missing_ok=True)
                raise ValueError(f"{path.name} is not an MCAP file ({stats['stopped_at']}); left as it is")
            recovery = {
                "recovered": True,
                "recovered_at": dt.datetime.now(dt.UTC).isoformat().replace("+00:00", "Z"),
                "original_bytes": original_size,
                "messages": messages,
                "chunks": stats["chunks"],
                "last_log_time_ns": last_ns,
                "stopped_at": stats["stopped_at"],
            }
            w.add_metadata(schemas.META_SUMMARY, schemas.meta_encode(summary.result()))
            w.add_metadata(schemas.META_RECOVERY, schemas.meta_encode(recovery))
            w.finish()
            dst.flush()
            os.fsync(dst.fileno())
        os.replace(tmp, path)
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    log.warning("recovered %s: %d messages in %d chunks kept (%s)", path.name, messages,
                stats["chunks"], stats["stopped_at"])
    return recovery
