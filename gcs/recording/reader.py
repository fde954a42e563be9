"""Reading dive files: their telemetry by time, over the chunks that read.

How the mcap library (1.6) reads, which this module builds on: a complete file ends with a
Footer pointing at the summary section (schemas, channels, statistics, one ChunkIndex per
chunk, metadata indexes). Its seeking reader trusts that index and raises in the middle of an
iteration when a chunk it points at does not decompress; so the chunk table used here is the
one :func:`gcs.recording.scan.inspect` checked (the index, verified, for a whole file; the
chunks a full walk found whole, for a damaged one), and each chunk is decoded with the
library's own ``breakup_chunk``. Finding the sample at a time costs one bisection of the chunk
table and one small chunk.
"""

from __future__ import annotations

import bisect
import json
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Message

from gcs.recording import schemas
from gcs.recording.scan import FileCheck, Gap, decode_chunk, describe, inspect


class IncompleteFile(ValueError):
    """The file holds no dive that can be read as it is (cut short, or nothing in it)."""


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
