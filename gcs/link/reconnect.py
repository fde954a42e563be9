"""Reopening a lost vehicle connection with exponential backoff: one rule for every link.

A link's reader thread calls :func:`reopen` while it has no connection: it waits the present
delay (cut short when the link is closing), tries to open once, and returns the delay for the
next try, doubled after a failure up to a cap, and back to the first after a success. The serial
and MAVLink links share it, so a vehicle that comes back is found as soon by either; they stop
their threads the same way too (:func:`stop_threads`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Protocol, TypeVar

BACKOFF_S = (0.05, 1.0)  # first retry delay, cap; doubled on each failed attempt

C = TypeVar("C")  # the link's connection


def reopen(wake: threading.Event, delay: float, open_fn: Callable[[], C],
           errors: tuple[type[BaseException], ...]) -> tuple[C | None, float, bool]:
    """``(connection or None, next delay, closing)`` after one wait and one attempt."""
    if wake.wait(delay):
        return None, delay, True
    try:
        conn = open_fn()
    except errors:
        return None, min(2.0 * delay, BACKOFF_S[1]), False
    return conn, BACKOFF_S[0], False


class Threaded(Protocol):
    """What :func:`stop_threads` needs of a link (the serial and MAVLink links have it)."""

    _lock: threading.Condition
    _closing: bool
    _wake: threading.Event
    _threads: list[threading.Thread]


def stop_threads(link: Threaded, timeout: float = 1.0) -> None:
    """End a link's reader and writer: ``_closing`` under its lock (the writer drains what is
    queued first), the reconnection wait cut short, each thread joined."""
    with link._lock:
        link._closing = True
        link._lock.notify_all()
    link._wake.set()
    for t in link._threads:
        t.join(timeout=timeout)
