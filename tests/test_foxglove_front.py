"""Where the Foxglove front may put its own frames between the SDK's (gcs/server/foxglove/front.py,
FrameEnds): frames serialized by the websockets library, fed in every split."""

from __future__ import annotations

import pytest
from websockets.frames import Frame, Opcode

from gcs.server.foxglove.front import FrameEnds

# payload lengths at each of the header's three length forms and their edges
SIZES = (0, 1, 125, 126, 127, 65535, 65536, 70000)


@pytest.mark.parametrize("mask", [False, True])
def test_frame_ends_are_found_from_the_headers_whatever_the_reads(mask):
    frames = [Frame(Opcode.BINARY if n % 2 else Opcode.TEXT, bytes(n % 251 for n in range(n))).serialize(mask=mask)
              for n in SIZES]
    stream = b"".join(frames)
    ends = set()
    at = 0
    for f in frames:
        at += len(f)
        ends.add(at)
    # one byte at a time: between frames exactly where one ends, never inside one
    e = FrameEnds()
    seen = set()
    for i in range(len(stream)):
        e.feed(stream[i:i + 1])
        if e.between:
            seen.add(i + 1)
    assert seen == ends
    # and in reads of any size, including ones that split a header
    for step in (2, 3, 7, 13, 1000, 65537, len(stream)):
        e = FrameEnds()
        for i in range(0, len(stream), step):
            e.feed(stream[i:i + step])
            assert e.between == (min(i + step, len(stream)) in ends)
