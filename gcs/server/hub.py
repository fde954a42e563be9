"""Telemetry fan-out that never waits on a subscriber.

The loop calls :meth:`TelemetryHub.publish` once per tick with the sample already encoded as
JSON text (encoded once, whatever the number of clients). Each subscriber has a bounded queue;
when a slow client lets it fill, the oldest message is dropped, so a stalled browser costs the
loop one ``put_nowait`` and costs the other clients nothing.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field


@dataclass(eq=False)
class Subscriber:
    queue: asyncio.Queue = field(default_factory=lambda: asyncio.Queue(maxsize=64))
    dropped: int = 0
    min_interval_s: float = 0.0  # the client's requested decimation, in vehicle time
    last_t: float = float("-inf")

    def offer(self, text: str) -> None:
        """Queue without waiting: when the client has let its queue fill, drop the oldest."""
        q = self.queue
        if q.full():
            try:
                q.get_nowait()
                self.dropped += 1
            except asyncio.QueueEmpty:
                pass
        q.put_nowait(text)


class TelemetryHub:
    def __init__(self, maxsize: int = 64):
        self.maxsize = maxsize
        self.subscribers: set[Subscriber] = set()

    def subscribe(self) -> Subscriber:
        s = Subscriber(queue=asyncio.Queue(maxsize=self.maxsize))
        self.subscribers.add(s)
        return s

    def unsubscribe(self, s: Subscriber) -> None:
        self.subscribers.discard(s)

    def publish(self, t: float, text: str) -> None:
        """Offer one message to every subscriber, each at its own requested rate."""
        for s in self.subscribers:
            if t - s.last_t < s.min_interval_s - 1e-9:
                continue
            s.last_t = t
            s.offer(text)

    def reset_decimation(self) -> None:
        """Decimation follows vehicle time; after a jump back (a replay seek, back to live) it
        would hold samples back, so every client starts afresh."""
        for s in self.subscribers:
            s.last_t = float("-inf")
