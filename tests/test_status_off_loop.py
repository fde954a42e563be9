"""Status requests cost the control loop no statistics, however many arrive.

The loop's timing percentiles are computed in the server from the samples the control process
sends (gcs.flight.loop.LoopStats.take_new / absorb), and concurrent status requests share one answer
from the loop.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from gcs.flight.loop import LoopStats
from gcs.offline.bench.launch import StationProcess

pytestmark = pytest.mark.station


def test_the_servers_copy_of_the_timing_gives_the_same_percentiles_for_every_window():
    rng = np.random.default_rng(3)
    loop, copy = LoopStats(window=50), LoopStats(window=50)
    for batch in (7, 0, 30, 61, 1):  # sent in batches as statuses go out; 61 > the window
        for _ in range(batch):
            loop.jitter_s.append(float(rng.exponential(1e-4)))
            loop.tick_s.append(float(rng.exponential(5e-4)))
            loop.ticks += 1
        loop.overruns += batch // 10
        copy.absorb(loop.take_new())
        for window in (None, 1, 5, 50, 4000):
            assert copy.summary(window) == loop.summary(window)
    assert copy.ticks == 99 and list(copy.jitter_s) == list(loop.jitter_s)
    # by hand: the last window's tick p50 is the median of the samples kept
    assert copy.summary(3)["tick_p50_ms"] == pytest.approx(float(np.median(list(loop.tick_s)[-3:])) * 1e3)
    assert loop.take_new()["tick_s"] == []  # each sample is sent once


def test_a_flood_of_status_requests_shares_the_loops_answers():
    st = StationProcess()
    try:
        def queries():
            return st.client.get("/api/v1/status").json()["control_process"]["status_queries"]

        q0 = queries()
        with ThreadPoolExecutor(20) as pool:
            loops = list(pool.map(lambda _: st.client.get("/api/v1/status", params={"window_ticks": 4000}).json()
                                  ["loop"], range(60)))
        asked = queries() - q0 - 1
        # one status request per tick at most is answered by the loop (each used to be one)
        assert asked <= 30, asked
        assert all(lp["window_ticks"] == min(4000, lp["ticks"]) and lp["rate_hz"] == 20.0 for lp in loops)
        w = st.client.get("/api/v1/status", params={"window_ticks": 5}).json()["loop"]
        assert w["window_ticks"] == 5 and w["tick_p99_ms"] > 0.0
    finally:
        st.stop()
