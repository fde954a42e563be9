"""Reading dive files: their metadata in microseconds, their telemetry by time.

How the mcap library (1.6) reads, which this module builds on:

* A complete file ends with a Footer record and the magic bytes. The Footer points at the
  summary section (schemas, channels, statistics, chunk indexes, metadata indexes) and at the
  summary offsets, which say where each of those groups starts and how long it is.
* ``make_reader(f).get_summary()`` parses the whole summary, one ChunkIndex per chunk: about
  0.15 s for a one-hour dive in 0.25 s chunks. The dive list only needs the metadata and the
  statistics, so :func:`read_info` follows the summary offsets to those two groups alone.
* ``iter_messages(topics, starting_at=, ending_at=, reverse=)`` selects chunks by their time
  range from the chunk indexes, decompresses only those, and yields in log-time order (or
  reversed). That is the time index a seek needs: finding the sample at a time costs one
  bisection of the chunk indexes and one small chunk.
* A truncated file (no Footer) makes ``get_summary`` raise; such files are rebuilt first
  (:mod:`gcs.recording.recovery`).
"""

from __future__ import annotations

import bisect
import io
import json
import struct
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Metadata, MetadataIndex, Statistics, SummaryOffset

from gcs.recording import schemas
from gcs.recording.scan import FileCheck, Gap, decode_chunk, describe, inspect

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4


class IncompleteFile(ValueError):
    """The file has no valid footer: it was not finished (crash, power cut, disk full)."""


@dataclass
class FileInfo:
    """What the dive list needs, read from the summary section only."""

    metadata: dict[str, dict] = field(default_factory=dict)  # record name -> decoded values
    message_counts: dict[str, int] = field(default_factory=dict)  # topic -> count
    message_start_ns: int = 0
    message_end_ns: int = 0


def _records(buf: bytes) -> Iterator[tuple[int, ReadDataStream]]:
    pos = 0
    while pos + 9 <= len(buf):
        opcode, length = struct.unpack_from("<BQ", buf, pos)
        body = buf[pos + 9: pos + 9 + length]
        if len(body) < length:
            raise IncompleteFile("record runs past the end of its group")
        yield opcode, ReadDataStream(io.BytesIO(body))
        pos += 9 + length


def read_footer(f) -> Footer:
    f.seek(0, io.SEEK_END)
    size = f.tell()
    if size < 8 + FOOTER_RECORD_SIZE + 8:
        raise IncompleteFile("too short to hold a footer")
    f.seek(size - FOOTER_RECORD_SIZE - 8)
    tail = f.read(FOOTER_RECORD_SIZE + 8)
    if tail[-8:] != MAGIC or tail[0] != Opcode.FOOTER:
        raise IncompleteFile("no footer at the end of the file")
    footer = Footer.read(ReadDataStream(io.BytesIO(tail[9:-8])))
    if footer.summary_start >= size or footer.summary_offset_start >= size:
        raise IncompleteFile("footer points outside the file")
    return footer


def is_complete(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            if f.read(8) != MAGIC:
                return False
            read_footer(f)
        return True
    except (OSError, IncompleteFile):
        return False


def read_info(path: Path) -> FileInfo:
    """Metadata and statistics of a complete file, without reading its chunk index."""
    info = FileInfo()
    with open(path, "rb") as f:
        footer = read_footer(f)
        if footer.summary_offset_start == 0:
            return _read_info_slowly(f)
        end = f.tell() - FOOTER_RECORD_SIZE - 8
        f.seek(footer.summary_offset_start)
        groups = {}
        for opcode, stream in _records(f.read(end - footer.summary_offset_start)):
            if opcode == Opcode.SUMMARY_OFFSET:
                o = SummaryOffset.read(stream)
                groups[o.group_opcode] = o
        channels = {}
        if Opcode.CHANNEL in groups:
            g = groups[Opcode.CHANNEL]
            f.seek(g.group_start)
            for opcode, stream in _records(f.read(g.group_length)):
                if opcode == Opcode.CHANNEL:
                    c = Channel.read(stream)
                    channels[c.id] = c.topic
        if Opcode.STATISTICS in groups:
            g = groups[Opcode.STATISTICS]
            f.seek(g.group_start)
            for opcode, stream in _records(f.read(g.group_length)):
                if opcode == Opcode.STATISTICS:
                    st = Statistics.read(stream)
                    info.message_counts = {channels.get(cid, str(cid)): n
                                           for cid, n in st.channel_message_counts.items()}
                    info.message_start_ns, info.message_end_ns = st.message_start_time, st.message_end_time
        if Opcode.METADATA_INDEX in groups:
            g = groups[Opcode.METADATA_INDEX]
            f.seek(g.group_start)
            indexes = [MetadataIndex.read(s) for op, s in _records(f.read(g.group_length))
                       if op == Opcode.METADATA_INDEX]
            for ix in indexes:
                f.seek(ix.offset)
                for opcode, stream in _records(f.read(ix.length)):
                    if opcode == Opcode.METADATA:
                        m = Metadata.read(stream)
                        info.metadata[m.name] = schemas.meta_decode(m.metadata)
    return info


def _read_info_slowly(f) -> FileInfo:
    f.seek(0)
    reader = make_reader(f)
    info = FileInfo()
    summary = reader.get_summary()
    if summary is not None and summary.statistics is not None:
        st = summary.statistics
        info.message_counts = {summary.channels[cid].topic: n for cid, n in st.channel_message_counts.items()}
        info.message_start_ns, info.message_end_ns = st.message_start_time, st.message_end_time
    for m in reader.iter_metadata():
        info.metadata[m.name] = schemas.meta_decode(m.metadata)
    return info


def iter_messages(path: Path, check: FileCheck) -> Iterator[tuple[str, bytes]]:
    """(topic, data) of every message in the chunks ``check`` found whole, in file order."""
    with open(path, "rb") as f:
        for ref in check.chunks:
            f.seek(ref.offset)
            try:
                _, records = decode_chunk(f.read(ref.length)[9:])
            except Exception:
                continue
            for r in records:
                if isinstance(r, Message):
                    yield check.channels.get(r.channel_id, str(r.channel_id)), r.data


@dataclass(frozen=True)
class Sample:
    """One recorded telemetry message: its log time, the JSON as written, decoded on demand."""

    log_ns: int
    raw: bytes

    def data(self) -> dict:
        return json.loads(self.raw)


class DiveReader:
    """Telemetry of one dive file, by time, over the chunks that read. Owns its file handle;
    one user at a time.

    The file is checked when opened (:func:`gcs.recording.scan.inspect`, or the check the caller
    already has): a whole file is read through its chunk index, a damaged one through the
    chunks a full walk found whole, so a seek or a play never touches a damaged byte.
    ``gaps`` lists the damaged regions in dive time; a chunk that fails to read later (the file
    changed under the reader) is skipped, added to ``gaps`` and reported to ``on_damage``.
    Chunks are decoded one at a time and the last few kept, so a seek costs one chunk.
    """

    CACHE = 3

    def __init__(self, path: Path, check: FileCheck | None = None, on_damage=None):
        self.path = Path(path)
        self.check = check if check is not None else inspect(self.path)
        if self.check.state in ("unreadable", "incomplete"):
            why = self.check.summary_text() if self.check.state == "unreadable" else self.check.reason
            raise IncompleteFile(f"{self.path.name}: {why}")
        self.on_damage = on_damage
        self.gaps: list[Gap] = list(self.check.gaps)
        self.metadata = self.check.metadata
        self._tel_ids = {cid for cid, topic in self.check.channels.items() if topic == schemas.TELEMETRY}
        self._chunks = list(self.check.chunks)
        self._starts = [c.start_ns for c in self._chunks]
        self._ends = [c.end_ns for c in self._chunks]
        self._decoded: OrderedDict[int, list[Sample]] = OrderedDict()
        self._f = open(self.path, "rb")
        try:
            first = self._one(reverse=False)
            last = self._one(reverse=True)
        except BaseException:
            self._f.close()
            raise
        if first is None:
            self._f.close()
            raise ValueError(f"{self.path.name} holds no telemetry")
        self.first, self.last = first, last
        self.count = self.check.message_counts.get(schemas.TELEMETRY, 0)

    @property
    def damaged(self) -> bool:
        return bool(self.gaps) or self.check.state == "damaged"

    @property
    def start_ns(self) -> int:
        return self.first.log_ns

    @property
    def duration_s(self) -> float:
        return (self.last.log_ns - self.first.log_ns) / 1e9

    def close(self) -> None:
        self._f.close()

    # --- chunks --------------------------------------------------------------------------------
    def _samples(self, i: int) -> list[Sample]:
        """The telemetry of chunk ``i`` (its position in file order), [] if it does not read."""
        hit = self._decoded.get(i)
        if hit is not None:
            self._decoded.move_to_end(i)
            return hit
        ref = self._chunks[i]
        try:
            self._f.seek(ref.offset)
            raw = self._f.read(ref.length)
            chunk, records = decode_chunk(raw[9:])
            out = sorted((Sample(r.log_time, r.data) for r in records
                          if isinstance(r, Message) and r.channel_id in self._tel_ids), key=lambda x: x.log_ns)
        except Exception as exc:
            out = []
            gap = Gap(None, None, None, ref.length, f"chunk at byte {ref.offset}: {describe(exc)}")
            if hasattr(self, "first"):
                gap.start_s = round((ref.start_ns - self.start_ns) / 1e9, 3)
                gap.end_s = round((ref.end_ns - self.start_ns) / 1e9, 3)
            self.gaps.append(gap)
            if self.on_damage is not None:
                self.on_damage(gap)
        self._decoded[i] = out
        while len(self._decoded) > self.CACHE:
            self._decoded.popitem(last=False)
        return out

    def _iter(self, *, starting_after: int | None = None, ending_before: int | None = None,
              ending_at: int | None = None, reverse: bool = False) -> Iterator[Sample]:
        order = range(len(self._chunks) - 1, -1, -1) if reverse else range(len(self._chunks))
        if not reverse and starting_after is not None:
            i = bisect.bisect_left(self._ends, starting_after)
            order = range(min(i, len(self._chunks)), len(self._chunks))
        hi = ending_before if ending_before is not None else None
        if reverse and (ending_before is not None or ending_at is not None):
            bound = ending_before if ending_before is not None else ending_at
            i = bisect.bisect_right(self._starts, bound)
            order = range(min(i, len(self._chunks)) - 1, -1, -1)
        for i in order:
            samples = self._samples(i)
            for s in (reversed(samples) if reverse else samples):
                if starting_after is not None and s.log_ns <= starting_after:
                    continue
                if hi is not None and s.log_ns >= hi:
                    continue
                if ending_at is not None and s.log_ns > ending_at:
                    continue
                yield s

    def _one(self, **kw) -> Sample | None:
        return next(self._iter(**kw), None)

    def at(self, time_s: float) -> Sample:
        """The sample shown at ``time_s`` into the dive: the last one at or before it."""
        ns = self.start_ns + int(round(max(0.0, time_s) * 1e9))
        if ns >= self.last.log_ns:
            return self.last
        return self._one(ending_at=ns, reverse=True) or self.first

    def after(self, s: Sample) -> Iterator[Sample]:
        """The samples after ``s``, in order."""
        return self._iter(starting_after=s.log_ns)

    def back(self, s: Sample, n: int) -> Sample:
        """The sample ``n`` before ``s`` (or the first one)."""
        out = s
        for i, prev in enumerate(self._iter(ending_before=s.log_ns, reverse=True)):
            out = prev
            if i + 1 >= n:
                break
        return out

    def time_s(self, s: Sample) -> float:
        return (s.log_ns - self.start_ns) / 1e9

    def telemetry(self) -> Iterator[dict]:
        """Every telemetry message that reads, decoded, in order."""
        for s in self._iter():
            yield s.data()
