"""The stations the tests fly: a `gcs run` process for a module, and putting it back between tests."""

from __future__ import annotations

from collections.abc import Iterator

from gcs.offline.bench.launch import StationProcess


def running(*args: str, **kw) -> Iterator[StationProcess]:
    """A module fixture's body: ``yield from running(...)`` starts `gcs run` and stops it after."""
    s = StationProcess(*args, **kw)
    try:
        yield s
    finally:
        s.stop()


def reset(c) -> None:
    """Leave a station as a new test expects it (``c``: an httpx client with the pilot token):
    disarmed, manual, the Case 2 gains, no trajectory, no disturbance."""
    c.post("/api/v1/disarm")
    c.put("/api/v1/modes", json={"auto_depth": False, "auto_heading": False})
    c.delete("/api/v1/trajectory")
    c.post("/api/v1/gains/preset", json={"name": "paper-case2"})
    c.post("/api/v1/sim/disturbance", json={})
