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

import io
import json
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Metadata, MetadataIndex, Statistics, SummaryOffset

from gcs.recording import schemas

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


@dataclass(frozen=True)
class Sample:
    """One recorded telemetry message: its log time, the JSON as written, decoded on demand."""

    log_ns: int
    raw: bytes

    def data(self) -> dict:
        return json.loads(self.raw)


class DiveReader:
    """Telemetry of one complete dive file, by time. Owns its file handle; one user at a time."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._f = open(self.path, "rb")
        try:
            read_footer(self._f)
            self._f.seek(0)
            self._reader = make_reader(self._f)
            self.summary = self._reader.get_summary()
            self.metadata = {m.name: schemas.meta_decode(m.metadata) for m in self._reader.iter_metadata()}
            first = self._one(reverse=False)
            last = self._one(reverse=True)
        except BaseException:
            self._f.close()
            raise
        if first is None:
            self._f.close()
            raise ValueError(f"{self.path.name} holds no telemetry")
        self.first, self.last = first, last
        counts = self.summary.statistics.channel_message_counts if self.summary.statistics else {}
        tel = [c.id for c in self.summary.channels.values() if c.topic == schemas.TELEMETRY]
        self.count = sum(counts.get(cid, 0) for cid in tel)

    @property
    def start_ns(self) -> int:
        return self.first.log_ns

    @property
    def duration_s(self) -> float:
        return (self.last.log_ns - self.first.log_ns) / 1e9

    def close(self) -> None:
        self._f.close()

    def _iter(self, **kw) -> Iterator[Sample]:
        for _, _, m in self._reader.iter_messages(topics=[schemas.TELEMETRY], **kw):
            yield Sample(m.log_time, m.data)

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
        """Every telemetry message of the dive, decoded, in order."""
        for s in self._iter():
            yield s.data()
