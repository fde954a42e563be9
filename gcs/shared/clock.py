"""Clocks: wall time when flying, a stepped clock in tests and offline runs.

The control loop asks its clock for the time and sleeps on it, never on the event loop
directly, so a test can run the loop on :class:`SteppedClock` and assert exact deadlines.
"""

from __future__ import annotations

import asyncio
import time
from typing import Protocol


class Clock(Protocol):
    """What the control loop needs of a clock: :class:`WallClock` or :class:`SteppedClock`."""

    def now(self) -> float: ...

    async def sleep_until(self, deadline: float) -> None: ...

    def sleep_until_blocking(self, deadline: float) -> None: ...


class WallClock:
    """Monotonic wall time; sleeping hands control back to the event loop."""

    def now(self) -> float:
        return time.monotonic()

    async def sleep_until(self, deadline: float) -> None:
        delay = deadline - time.monotonic()
        if delay > 0:
            await asyncio.sleep(delay)
        else:
            await asyncio.sleep(0)

    def sleep_until_blocking(self, deadline: float) -> None:
        delay = deadline - time.monotonic()
        if delay > 0:
            time.sleep(delay)


class SteppedClock:
    """Virtual time that jumps to each deadline: a 30 s dive runs in milliseconds.

    ``tick_cost`` adds virtual time per call to :meth:`charge`, so tests can model a slow tick
    and check the loop's overrun accounting.
    """

    def __init__(self, start: float = 0.0) -> None:
        self.t = start

    def now(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt

    async def sleep_until(self, deadline: float) -> None:
        if deadline > self.t:
            self.t = deadline
        await asyncio.sleep(0)

    def sleep_until_blocking(self, deadline: float) -> None:
        if deadline > self.t:
            self.t = deadline
