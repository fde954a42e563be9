"""Running the virtual board in real time: vehicle time kept in step with the wall clock, and
frames written at the pace a UART line of the configured baud would carry them.

The state machine (:mod:`gcs.devices.board.board`) knows no clock; this is the only place that reads
one, and the writer thread keeps a slow reader from stalling the physics.
"""

from __future__ import annotations

import queue
import threading
import time

from gcs.devices.board.board import VirtualVehicle
from gcs.link import protocol as proto


class PacedWriter:
    """Writes frames in order from its own thread, each after its line time at ``baud``."""

    def __init__(self, transport, baud: int):
        self.transport = transport
        self.byte_s = proto.BITS_PER_BYTE / baud
        self.q: queue.Queue[bytes | None] = queue.Queue(maxsize=256)
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name="device-writer", daemon=True)
        self._thread.start()

    def put(self, data: bytes) -> None:
        if not data:
            return
        try:
            self.q.put_nowait(data)
        except queue.Full:
            self.dropped += 1

    def _run(self) -> None:
        free_at = time.monotonic()
        while (data := self.q.get()) is not None:
            now = time.monotonic()
            free_at = max(now, free_at) + len(data) * self.byte_s
            time.sleep(max(0.0, free_at - now))
            if not self.transport.write(data):
                self.dropped += 1

    def close(self) -> None:
        self.q.put(None)
        self._thread.join(timeout=1.0)


def serve(transport, vv: VirtualVehicle, *, baud: int, stop: threading.Event) -> None:
    """Run the virtual vehicle in real time until ``stop`` is set."""
    writer = PacedWriter(transport, baud)
    t0 = time.monotonic()
    was_attached = False
    try:
        while not stop.is_set():
            data = transport.read(max(0.0, t0 + vv.t + vv.dt - time.monotonic()))
            if transport.attached and not was_attached:
                # A pty shows a station arriving, which a UART cannot: start a fresh session
                # and announce the board as it would at boot.
                vv.handshake_ok, vv.last_seq = False, None
                writer.put(vv.boot())
            was_attached = transport.attached
            if data:
                writer.put(vv.receive(data))
            now = time.monotonic() - t0
            if now - vv.t > 1.0:  # the process was suspended: carry on from here, do not race
                vv.log(f"t={vv.t:.3f} device fell {now - vv.t:.1f} s behind real time")
                t0 += now - vv.t
                now = vv.t
            writer.put(vv.advance(now))
    finally:
        writer.close()
