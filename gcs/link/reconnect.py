"""Reopening a lost vehicle connection with exponential backoff: one rule for every link.

A link's reader thread calls :func:`reopen` while it has no connection: it waits the present
delay (cut short when the link is closing), tries to open once, and returns the delay for the
next try, doubled after a failure up to a cap, and back to the first after a success. The serial
and MAVLink links share it, so a vehicle that comes back is found as soon by either; they stop
their threads the same way too (:func:`start_threads`, :func:`stop_threads`).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import Protocol, TypeVar

BACKOFF_S = (0.05, 1.0)  # first retry delay, cap; doubled on each failed attempt
#: a link's reader and writer are on the flight path: as the loop, they ask for SCHED_FIFO (one
#: above the loop, so a sample is parsed before the tick that flies on it)
IO_PRIORITY = 11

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
    io_realtime: bool


def start_threads(link: Threaded, targets: tuple[tuple[Callable[[], None], str], ...]) -> None:
    """Start a link's reader and writer, each asking for SCHED_FIFO at IO_PRIORITY itself
    (``link.io_realtime`` says whether it was granted). A thread takes its scheduling class from
    the thread that starts it, and the link is opened before the loop asks for its own: without
    this, under load the port's reader waits behind everything else while the loop, in the
    real-time class, decides from its silence that the vehicle went quiet."""

    def run(target: Callable[[], None]) -> None:
        if os.environ.get("GCS_REALTIME") != "0":
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(IO_PRIORITY))
                link.io_realtime = True
            except (OSError, AttributeError):
                pass
        target()

    for target, name in targets:
        t = threading.Thread(target=run, args=(target,), name=name, daemon=True)
        t.start()
        link._threads.append(t)


def stop_threads(link: Threaded, timeout: float = 1.0) -> None:
    """End a link's reader and writer: ``_closing`` under its lock (the writer drains what is
    queued first), the reconnection wait cut short, each thread joined."""
    with link._lock:
        link._closing = True
        link._lock.notify_all()
    link._wake.set()
    for t in link._threads:
        t.join(timeout=timeout)
