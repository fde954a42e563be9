"""Replay pacing on a stepped clock: the dive plays at ``speed`` times the wall clock it is given,
so the position after each step of that clock is known exactly, and nothing moves while the
clock stands. The dive: ticks 1 to 199 at 20 Hz (tick 0 is disarmed, not recorded), so dive time
x (seconds since the first sample) is tick 1 + x / 0.05; the clock is stepped to the middle of
a tick, so that the last tick at or before the target is not a matter of rounding."""

from __future__ import annotations

import threading

import pytest

from gcs.recording.reader import DiveReader
from gcs.recording.replay import ReplaySession
from tests.recording_files import synthetic_dive
from tests.waiting import wait_until


class SteppedClock:
    def __init__(self):
        self.now = 100.0
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            return self.now

    def step(self, dt: float) -> None:
        with self._lock:
            self.now += dt


@pytest.fixture(scope="module")
def dive(tmp_path_factory):
    """A 199-tick dive written by the recorder."""
    return synthetic_dive(tmp_path_factory.mktemp("paced"), 199)


def test_the_position_follows_the_stepped_clock_times_the_speed(dive):
    clock = SteppedClock()
    seqs: list[int] = []
    s = ReplaySession(DiveReader(dive), "paced", lambda sess, smp, data, rw: seqs.append(data["seq"]), clock=clock)
    try:
        assert s.time_s == 0.0
        s.play()
        clock.step(1.025)  # at speed 1: dive time 1.025 s, the tick of 1.00 s
        wait_until(lambda: s.state()["seq"] == 21, "the tick of dive time 1.00 s")
        s.set_speed(4.0)
        clock.step(0.5)  # half a second at speed 4: two dive seconds more, 3.025 s
        wait_until(lambda: s.state()["seq"] == 61, "the tick of dive time 3.00 s")
        seen = list(seqs)
        threading.Event().wait(0.6)  # the replay thread wakes at least every 0.25 s of real time
        assert s.state()["seq"] == 61 and seqs == seen  # the clock stood still: so did the dive
        s.pause()
        clock.step(10.0)  # paused: wall time passes, the dive does not
        threading.Event().wait(0.3)
        assert s.state()["seq"] == 61
        s.set_speed(0.5)
        s.play()  # from the sample shown, 3.00 s
        clock.step(0.21)  # 0.105 dive seconds at half speed: 3.105 s, the tick of 3.10 s
        wait_until(lambda: s.state()["seq"] == 63, "the tick of dive time 3.10 s")
        assert seqs[len(seen):] == [62, 63]  # every sample shown, once, in order
        assert seqs == list(range(seqs[0], 64)) and seqs[0] in (1, 2)
    finally:
        s.close()
