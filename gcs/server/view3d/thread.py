"""The 3D view's own thread: the control loop hands over samples, the thread draws the newest.

The loop must never wait on a browser, on viser's message buffers or on numpy work for the
scene, so the hand-over is a single reference swapped by :meth:`Pusher.offer` (no queue, no
lock); a daemon thread wakes at most ``rate_hz`` times a second and draws whatever is newest.
Older samples are simply dropped, as a display only needs the present. Nothing here knows
about viser: the thread is given a ``draw`` function.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

log = logging.getLogger(__name__)


class Pusher:
    """Calls ``draw(sample)`` with the newest offered sample, at most ``rate_hz`` times a second.

    ``draw`` is an attribute looked up on every iteration, so it may be replaced while the
    thread runs (tests do, to block or count draws).
    """

    def __init__(self, draw: Callable[[dict], None], rate_hz: float, *, name: str = "view3d-pusher") -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        self.draw = draw
        self._period = 1.0 / float(rate_hz)
        # The only state shared with the caller: a reference swapped by offer().
        self._latest: dict | None = None
        self._closed = False
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.thread.start()

    @property
    def latest(self) -> dict | None:
        """The newest offered sample (drawn or not yet)."""
        return self._latest

    def offer(self, sample: dict) -> None:
        """Remember ``sample`` as the newest state; returns immediately.

        The dict is shallow-copied (a handful of keys) so the caller may reuse or mutate its
        own dict, and so the thread can tell a new sample from the one it already drew by
        identity alone. No lock is taken: rebinding an attribute is atomic in CPython.
        Ignored once closed.
        """
        if not self._closed:
            self._latest = dict(sample)

    def close(self) -> None:
        """Stop the thread and wait for it (a draw in progress finishes first). Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        # A render takes milliseconds; the timeout only guards against a wedged viser call.
        self.thread.join(timeout=5.0)

    def _run(self) -> None:
        """Draw the newest sample, at most once per period.

        Each iteration starts at least one period after the previous one started, so the
        scene is never written more often than ``rate_hz``; a render slower than the period
        just lowers the rate, it never queues up work. A failing render is logged and the loop
        carries on: a bad sample must not take the view down for the rest of the run.
        """
        drawn: dict | None = None
        failures = 0
        while not self._stop.is_set():
            t0 = time.monotonic()
            sample = self._latest
            if sample is not None and sample is not drawn:
                drawn = sample
                try:
                    self.draw(sample)
                except Exception:
                    failures += 1
                    # Full traceback the first time, then only occasionally: the loop runs
                    # at rate_hz and a persistent fault would otherwise flood the log.
                    if failures == 1 or failures % 100 == 0:
                        log.exception("3D view: failed to draw a sample (%d failures)", failures)
            remaining = self._period - (time.monotonic() - t0)
            if remaining > 0:
                self._stop.wait(remaining)
