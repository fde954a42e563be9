"""Waiting for a condition in tests: poll until it holds; not holding in time is a failure,
not a measurement."""

from __future__ import annotations

import json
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


def recv_type(ws, kind: str, timeout: float = 5.0) -> dict:
    """The next message of type ``kind`` on a websocket (others are skipped); fail after ``timeout``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = json.loads(ws.recv(timeout=timeout))
        if msg["type"] == kind:
            return msg
    raise AssertionError(f"no {kind} message")
