"""Waiting for a condition in tests: poll until it holds; not holding in time is a failure,
not a measurement."""

from __future__ import annotations

import time


def wait_until(predicate, what: str, timeout: float = 20.0, poll: float = 0.05):
    """Poll ``predicate()`` until it is truthy and return its value; fail after ``timeout``."""
    deadline = time.monotonic() + timeout
    while True:
        v = predicate()
        if v:
            return v
        assert time.monotonic() < deadline, f"{what}: not reached in {timeout} s"
        time.sleep(poll)
