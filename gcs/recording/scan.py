"""A dive file read record by record, whatever happened to it: damage located, not fatal.

The mcap library's readers stop at the first bad byte (the stream reader) or trust the summary
section blindly (the seeking reader: a chunk whose bytes were overwritten is a decompression
error in the middle of a download). This module reads the records itself, with the library's
record classes, and when a record is torn, corrupt or of an unknown type it marks the bytes as
damaged and *resynchronises*: it looks further on for the next record that proves itself whole,
a Chunk whose data decompresses and matches its CRC (or a Metadata record this station writes).
Everything after a damaged region is therefore found again, which is what a salvage needs.

:func:`walk` yields what it finds in file order; :func:`inspect` is the check run when a dive
is opened or listed: fast for a whole file (the footer's summary CRC, the data section CRC the
station's writer records, each chunk index pointing at a chunk of that length), a full walk
only for a file that fails it. Times in :class:`Gap` are dive time: seconds since the dive's
first tick, as the dive metadata's ``start_unix`` anchors log times (see gcs.recording.writer).
"""

from __future__ import annotations

import io
import mmap
import re
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    Footer,
    Header,
    Message,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)
from mcap.stream_reader import breakup_chunk

from gcs.recording import schemas

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
FOOTER_BYTES = 9 + 8 + 8 + 4
_TOP = {int(o) for o in Opcode}
_CANDIDATE = re.compile(b"[\x06\x0c]")  # where a resynchronisation may land: Chunk, Metadata
_OUR_METADATA = {schemas.META_DIVE, schemas.META_SUMMARY, schemas.META_RECOVERY}


@dataclass(frozen=True)
class ChunkRef:
    """A chunk known to be whole: where it is and the log times it covers."""

    offset: int
    length: int
    start_ns: int
    end_ns: int


@dataclass(frozen=True)
class Damage:
    """Bytes [start, end) that hold nothing readable, and why."""

    start: int
    end: int
    why: str


@dataclass
class Gap:
    """What a damaged region cost, in the dive's terms."""

    start_s: float | None  # dive time of the last message read before it (None: before any)
    end_s: float | None  # of the first message read after it (None: nothing after it)
    messages: int | None  # messages lost (from sequence numbers; None: not knowable)
    bytes: int
    why: str

    def text(self) -> str:
        where = (f"t = {self.start_s:.1f}–{self.end_s:.1f} s unreadable" if self.start_s is not None
                 and self.end_s is not None else f"after t = {self.start_s:.1f} s unreadable"
                 if self.start_s is not None else f"before t = {self.end_s:.1f} s unreadable"
                 if self.end_s is not None else "unreadable")
        lost = f", {self.messages} messages lost" if self.messages else ""
        return f"{where} ({self.bytes} damaged bytes{lost})"

    def to_json(self) -> dict:
        return {"start_s": self.start_s, "end_s": self.end_s, "messages": self.messages,
                "bytes": self.bytes, "why": self.why, "text": self.text()}


class Unreadable(ValueError):
    """Not a dive file at all (empty, foreign, or no whole record in it)."""


def describe(exc: BaseException) -> str:
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _record(buf, pos: int) -> tuple[int, bytes, int]:
    """(opcode, body, end) of the record at ``pos``; ValueError if it is not a whole record."""
    if pos + 9 > len(buf):
        raise ValueError("the file ends inside a record header (cut short)")
    op, length = struct.unpack_from("<BQ", buf, pos)
    if op not in _TOP:
        raise ValueError(f"no record starts here (byte 0x{op:02x})")
    end = pos + 9 + length
    if end > len(buf):
        raise ValueError("a record runs past the end of the file (cut short)")
    return op, buf[pos + 9:end], end


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


def decode_chunk(body: bytes) -> tuple[Chunk, list]:
    """A chunk record's body, decompressed and CRC-checked: (chunk, its records)."""
    chunk = Chunk.read(_stream(body))
    records = breakup_chunk(chunk, validate_crc=True)
    for r in records:
        if isinstance(r, Message) and not chunk.message_start_time <= r.log_time <= chunk.message_end_time:
            raise ValueError("a message lies outside its chunk's time range")
    return chunk, records


def _proves_itself(buf, pos: int) -> bool:
    try:
        op, body, _ = _record(buf, pos)
        if op == Opcode.CHUNK:
            decode_chunk(body)
            return True
        if op == Opcode.METADATA:
            return Metadata.read(_stream(body)).name in _OUR_METADATA
    except Exception:
        return False
    return False


def _resync(buf, start: int) -> int | None:
    for m in _CANDIDATE.finditer(buf, start):
        if _proves_itself(buf, m.start()):
            return m.start()
    return None


def walk(buf, pos: int = len(MAGIC)) -> Iterator[tuple]:
    """The data section's records in file order, damage stepped over:

    ``("header", Header)``, ``("schema", Schema)``, ``("channel", Channel)``,
    ``("metadata", Metadata)``, ``("chunk", ChunkRef, records)``, ``("damage", Damage)``, and
    last ``("end", offset, why)`` (a DataEnd record, or the end of the file)."""
    n = len(buf)
    while pos < n:
        try:
            op, body, end = _record(buf, pos)
            if op == Opcode.CHUNK:
                chunk, records = decode_chunk(body)
                event = ("chunk", ChunkRef(pos, end - pos, chunk.message_start_time, chunk.message_end_time),
                         records)
            elif op == Opcode.HEADER:
                event = ("header", Header.read(_stream(body)))
            elif op == Opcode.SCHEMA:
                event = ("schema", Schema.read(_stream(body)))
            elif op == Opcode.CHANNEL:
                event = ("channel", Channel.read(_stream(body)))
            elif op == Opcode.METADATA:
                event = ("metadata", Metadata.read(_stream(body)))
            elif op in (Opcode.DATA_END, Opcode.FOOTER):
                yield ("end", pos, "end of the data section")
                return
            elif op in (Opcode.MESSAGE_INDEX, Opcode.ATTACHMENT):
                event = None  # rebuilt by any writer; nothing of the dive in them
            else:
                raise ValueError(f"a {Opcode(op).name} record inside the data section")
        except Exception as exc:
            nxt = _resync(buf, pos + 1)
            yield ("damage", Damage(pos, n if nxt is None else nxt, describe(exc)))
            if nxt is None:
                yield ("end", n, "end of the file")
                return
            pos = nxt
            continue
        if event is not None:
            yield event
        pos = end
    yield ("end", n, "end of the file")


# --- the check run when a dive is opened -------------------------------------------------------------

@dataclass
class FileCheck:
    """What a file holds and whether it can be believed.

    ``state``: ``complete`` (footer, summary and data check out), ``damaged`` (something does
    not; ``damage`` and ``gaps`` say what), ``incomplete`` (no footer: a dive cut short), or
    ``unreadable`` (no dive in it at all; ``reason`` says why)."""

    state: str
    reason: str | None = None
    chunks: list[ChunkRef] = field(default_factory=list)  # every whole chunk, in file order
    channels: dict[int, str] = field(default_factory=dict)  # channel id -> topic
    metadata: dict[str, dict] = field(default_factory=dict)
    message_counts: dict[str, int] = field(default_factory=dict)  # topic -> messages readable
    damage: list[Damage] = field(default_factory=list)
    gaps: list[Gap] = field(default_factory=list)
    messages: int = 0  # readable
    messages_expected: int | None = None  # what the file says it held (statistics, sequence numbers)

    def summary_text(self) -> str:
        """``412 of 416 messages; t = 10.2–10.5 s unreadable``, or the reason."""
        if self.state == "unreadable":
            return self.reason or "unreadable"
        head = (f"{self.messages} of {self.messages_expected} messages" if self.messages_expected
                else f"{self.messages} messages")
        return "; ".join([head, *(g.text() for g in self.gaps)]) if self.gaps else head


def _open(path: Path):
    with open(path, "rb") as f:
        size = f.seek(0, io.SEEK_END)
        if size == 0:
            return b""
        return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)


def _footer(buf) -> Footer | None:
    n = len(buf)
    if n < len(MAGIC) * 2 + FOOTER_BYTES or buf[n - 8:] != MAGIC or buf[n - 8 - FOOTER_BYTES] != Opcode.FOOTER:
        return None
    footer = Footer.read(_stream(buf[n - 8 - FOOTER_BYTES + 9:n - 8]))
    if footer.summary_start >= n or footer.summary_offset_start >= n:
        return None
    return footer


def _crc(buf, end: int) -> int:
    """CRC-32 of ``buf[:end]`` without copying it."""
    with memoryview(buf) as mv:
        return zlib.crc32(mv[:end])


def _summary_records(buf, start: int, end: int) -> Iterator[tuple[int, bytes]]:
    pos = start
    while pos < end:
        op, body, nxt = _record(buf, pos)
        if nxt > end:
            raise ValueError("a summary record runs past the footer")
        yield op, body
        pos = nxt


def _whole(buf, footer: Footer, verify_chunks: bool) -> FileCheck | str:
    """The fast check of a file with a footer: a FileCheck, or why it fails (then: walk it)."""
    n = len(buf)
    footer_at = n - 8 - FOOTER_BYTES
    if footer.summary_start == 0:
        return "the file has no summary section"
    if footer.summary_crc:
        with memoryview(buf) as mv:
            crc = zlib.crc32(mv[footer.summary_start:footer_at])
        prefix = struct.pack("<BQQQ", Opcode.FOOTER, 20, footer.summary_start, footer.summary_offset_start)
        crc = zlib.crc32(prefix, crc)
        if crc != footer.summary_crc:
            return "the summary section does not match its CRC"
    check = FileCheck("complete")
    indexes: list[ChunkIndex] = []
    meta_at: list[MetadataIndex] = []
    stats = None
    try:
        for op, body in _summary_records(buf, footer.summary_start, footer_at):
            if op == Opcode.CHUNK_INDEX:
                indexes.append(ChunkIndex.read(_stream(body)))
            elif op == Opcode.CHANNEL:
                c = Channel.read(_stream(body))
                check.channels[c.id] = c.topic
            elif op == Opcode.STATISTICS:
                stats = Statistics.read(_stream(body))
            elif op == Opcode.METADATA_INDEX:
                meta_at.append(MetadataIndex.read(_stream(body)))
        # the data section ends with a DataEnd just before the summary
        op, body, end = _record(buf, footer.summary_start - 13)
        if op != Opcode.DATA_END or end != footer.summary_start:
            return "no data-end record before the summary section"
        data_crc = struct.unpack_from("<I", body)[0]
        if data_crc and _crc(buf, footer.summary_start - 13) != data_crc:
            return "the data section does not match its CRC"
        for ix in indexes:
            try:
                at = ix.chunk_start_offset
                if at + 9 > n:
                    raise ValueError("past the end of the file")
                op, length = struct.unpack_from("<BQ", buf, at)
                if op != Opcode.CHUNK or 9 + length != ix.chunk_length or at + ix.chunk_length > n:
                    raise ValueError("no chunk of the indexed length there")
                if verify_chunks and not data_crc:
                    # files written without a data CRC: check each chunk's own
                    decode_chunk(_record(buf, at)[1])
            except Exception as exc:
                return f"the chunk at byte {ix.chunk_start_offset} does not read: {describe(exc)}"
            check.chunks.append(ChunkRef(ix.chunk_start_offset, ix.chunk_length, ix.message_start_time,
                                         ix.message_end_time))
        for mi in meta_at:
            op, body, end = _record(buf, mi.offset)
            if op != Opcode.METADATA:
                return f"the metadata index points at no metadata at byte {mi.offset}"
            m = Metadata.read(_stream(body))
            check.metadata[m.name] = schemas.meta_decode(m.metadata)
    except Exception as exc:
        return f"the summary section does not read: {describe(exc)}"
    check.chunks.sort(key=lambda c: c.offset)
    if stats is not None:
        check.message_counts = {check.channels.get(cid, str(cid)): k for cid, k in stats.channel_message_counts.items()}
        check.messages = check.messages_expected = stats.message_count
    return check


def fallback_channels() -> dict[int, str]:
    """The channel ids this station's writer gives (registration order, from 1): used when the
    chunk that defined them is lost, so that later chunks still say what they hold."""
    return {i + 1: topic for i, topic in enumerate(schemas.SCHEMAS)}


def walk_check(buf, footer_ok: bool, why: str | None) -> FileCheck:
    """The full walk of a file that failed the fast check: every whole chunk, every gap."""
    check = FileCheck("damaged" if footer_ok else "incomplete", reason=why)
    header = False
    last: tuple[int, int] | None = None  # (log_ns, sequence) of the last message read
    pending: Damage | None = None
    max_seq = 0
    channels: dict[int, str] = {}
    counts: dict[str, int] = {}
    gaps_raw: list[tuple[Damage, tuple | None, tuple | None]] = []
    for event in walk(buf):
        kind = event[0]
        if kind == "header":
            header = True
        elif kind == "channel":
            channels[event[1].id] = event[1].topic
        elif kind == "metadata":
            try:
                check.metadata[event[1].name] = schemas.meta_decode(event[1].metadata)
            except ValueError:
                pass
        elif kind == "chunk":
            ref, records = event[1], event[2]
            check.chunks.append(ref)
            msgs = [r for r in records if isinstance(r, Message)]
            for r in records:
                if isinstance(r, Channel):
                    channels[r.id] = r.topic
            if msgs:
                first = (msgs[0].log_time, msgs[0].sequence)
                if pending is not None:
                    gaps_raw.append((pending, last, first))
                    pending = None
                for m in msgs:
                    topic = channels.get(m.channel_id) or fallback_channels().get(m.channel_id, str(m.channel_id))
                    counts[topic] = counts.get(topic, 0) + 1
                    max_seq = max(max_seq, m.sequence)
                last = (msgs[-1].log_time, msgs[-1].sequence)
                check.messages += len(msgs)
        elif kind == "damage":
            d = event[1]
            check.damage.append(d)
            pending = d if pending is None else Damage(pending.start, d.end, pending.why)
    if pending is not None:
        gaps_raw.append((pending, last, None))
    if not header and not check.chunks:
        check.state = "unreadable"
        check.reason = ("the file is empty" if len(buf) == 0 else "not an MCAP file" if buf[:8] != MAGIC
                        else "no readable record in it")
        return check
    check.channels = {**fallback_channels(), **channels}
    check.message_counts = counts
    anchor = _anchor_ns(check)
    for d, before, after in gaps_raw:
        tail = after is None
        if tail and not footer_ok and d.why.endswith("(cut short)"):
            continue  # the torn end of a dive cut short: expected, nothing after it was written
        lost = None if tail else max(0, after[1] - before[1] - 1) if before else max(0, after[1] - 1)
        check.gaps.append(Gap(None if before is None else round((before[0] - anchor) / 1e9, 3),
                              None if after is None else round((after[0] - anchor) / 1e9, 3),
                              lost, d.end - d.start, d.why))
    check.messages_expected = max_seq if max_seq > check.messages else None
    return check


def _anchor_ns(check: FileCheck) -> int:
    start = check.metadata.get(schemas.META_DIVE, {}).get("start_unix")
    if isinstance(start, (int, float)):
        return int(round(start * 1e9))
    return min((c.start_ns for c in check.chunks), default=0)


def inspect_buffer(buf, verify_chunks: bool = True) -> FileCheck:
    if len(buf) < len(MAGIC) or buf[:len(MAGIC)] != MAGIC:
        return walk_check(buf, False, "not an MCAP file")
    footer = None
    try:
        footer = _footer(buf)
    except Exception:
        footer = None
    if footer is None:
        return walk_check(buf, False, "no footer: the dive was cut short")
    result = _whole(buf, footer, verify_chunks)
    if isinstance(result, FileCheck):
        return result
    return walk_check(buf, True, result)


def inspect(path: Path, verify_chunks: bool = True) -> FileCheck:
    """Check ``path`` (see the module's docstring). Never raises for what the file holds."""
    buf = _open(Path(path))
    try:
        return inspect_buffer(buf, verify_chunks)
    finally:
        if isinstance(buf, mmap.mmap):
            buf.close()
