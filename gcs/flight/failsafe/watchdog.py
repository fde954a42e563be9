"""The one failsafe that cannot live in the tick: it guards the tick itself.

It runs in its own thread, so it still works when the loop is stuck (a blocked event loop in
the single-process station, a hung tick in the control process), and sends neutral through the
link when the loop has not ticked for a few periods.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from gcs.flight.failsafe.config import EPS

if TYPE_CHECKING:
    from gcs.flight.loop import ControlLoop
    from gcs.link import VehicleLink

log = logging.getLogger(__name__)


class LoopWatchdog:
    """Sends neutral through the link, from its own thread, when the control loop stalls.

    The loop stamps ``loop.last_tick_clock`` when each tick starts. If ``stall_s`` passes
    without a new stamp (the event loop is blocked, or a tick hangs), :meth:`check` commands
    neutral, and repeats it every ``stall_s`` while the stall lasts. It counts stalls for the
    station, which logs them from the loop once it runs again: events and alarms are only
    touched from the loop, never from this thread.

    ``stall_s`` is in vehicle periods, not time-scaled ones: a stall holds a real vehicle's last
    command for real seconds, while a faster-than-real-time simulator stalls along with the loop.
    """

    def __init__(self, loop: ControlLoop, link: VehicleLink, *, stall_s: float,
                 now: Callable[[], float] = time.monotonic, poll_s: float | None = None) -> None:
        self.loop = loop
        self.link = link
        self.stall_s = stall_s
        self.now = now
        self.poll_s = poll_s if poll_s is not None else min(0.02, stall_s / 4.0)
        self.stalled = False
        self.stalls = 0
        self.neutral_sent = 0
        self.longest_stall_s = 0.0
        self._last_neutral = -math.inf
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def check(self, now: float) -> bool:
        """One look at the loop; True when it is stalled (and neutral was sent or is held)."""
        last = self.loop.last_tick_clock
        if not math.isfinite(last) or now - last < self.stall_s - EPS:
            self.stalled = False
            return False
        if not self.stalled:
            self.stalled = True
            self.stalls += 1
        self.longest_stall_s = max(self.longest_stall_s, now - last)
        if now - self._last_neutral >= self.stall_s - EPS:
            self._last_neutral = now
            self.neutral_sent += 1
            try:
                self.link.neutral()
            except Exception:  # the thread must survive a link that is itself failing
                log.exception("watchdog could not send neutral")
        return True

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="loop-watchdog", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.poll_s):
            self.check(self.now())

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
