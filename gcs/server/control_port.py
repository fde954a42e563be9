"""The server's side of the control loop: hand it commands, receive what it produces.

Two ports with one interface, so the server cannot tell where the loop runs:

- :class:`ControlProcessPort` (``gcs run``): the flight runs in a control process of its own
  (:mod:`gcs.flight.process`), reached over :mod:`gcs.shared.channel`; it starts that
  process, or reattaches to one still flying from a server that died;
- :class:`InProcessControl` (``--single-process``, stepped-clock tests): the flight runs as an
  asyncio task of this process.

``call(command)`` waits for the loop's answer: ``(result, state)``, or the refusal raised as
:class:`sim.errors.RangeError` (422) or :class:`gcs.shared.errors.Conflict` (409) /
:class:`gcs.shared.errors.Unavailable` (503). ``out(topic,
payload)`` (set by the station) receives telemetry, commands, events and alarms in order.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import logging
import os
import pickle
import signal
import subprocess
import sys
import time

from gcs.flight import commands as cmd
from gcs.flight.loop import LoopStats
from gcs.shared import bus
from gcs.shared import channel as chan
from gcs.shared.errors import Conflict, Unavailable
from sim.errors import RangeError

log = logging.getLogger(__name__)

#: How long a command may wait for the loop before the API answers 503.
ANSWER_TIMEOUT_S = 3.0
START_TIMEOUT_S = 60.0
#: Pauses between attempts to start a control process again after one died and the first
#: attempt failed (the first attempt is at once).
RESTART_BACKOFF_S = (0.5, 1.0, 2.0, 5.0)
#: The server says it is alive this often, so that the control process can tell a server that
#: stopped reading (hung, stopped) from one with nothing to say (gcs.flight.process.SERVER_SILENT_S).
PING_S = 0.25


def decode(reply) -> tuple:
    """``(result, state)`` of a reply, or raise its refusal."""
    if reply[0] == "ok":
        return reply[1], reply[2]
    _, kind, field, value, allowed, message = reply
    if kind == "range":
        raise RangeError(field, value, allowed, message)
    raise (Conflict if kind == "conflict" else Unavailable)(message)


class _Port:
    out = staticmethod(lambda topic, payload: None)
    #: Is the flight reachable (its state and telemetry current)? If not, why not.
    up = True
    lost_why: str | None = None

    def __init__(self):
        self._aio: asyncio.AbstractEventLoop | None = None

    async def call(self, command: cmd.Command, source: str = "api", on_reply=None) -> tuple:
        """``on_reply(reply)``: called where the reply is read, before the caller resumes."""
        aio = asyncio.get_running_loop()
        fut = aio.create_future()

        def answer(r):
            if on_reply is not None:
                on_reply(r)
            def settle():
                if not fut.done():
                    fut.set_result(r)
            aio.call_soon_threadsafe(settle)

        self.submit(command, source, answer)
        try:
            # asyncio.timeout, not wait_for: on Python 3.11 a wait_for whose future is answered
            # as its task is cancelled swallows the cancellation (an abort would not stop the
            # task that sent the command)
            async with asyncio.timeout(ANSWER_TIMEOUT_S):
                reply = await fut
        except TimeoutError:
            raise Unavailable(f"{command.name}: the control loop did not answer within "
                                      f"{ANSWER_TIMEOUT_S:g} s") from None
        return decode(reply)


class InProcessControl(_Port):
    """The flight as an asyncio task of the server process."""

    def __init__(self, flight):
        super().__init__()
        self.flight = flight
        self._task: asyncio.Task | None = None

    @property
    def out(self):
        return self.flight.out

    @out.setter
    def out(self, fn):
        self.flight.out = fn

    async def start(self) -> None:
        self._task = asyncio.create_task(self.flight.loop.run(), name="control-loop")
        self.flight.failsafes.watchdog.start()

    async def stop(self) -> None:
        f = self.flight
        f.failsafes.watchdog.stop()
        f.apply_now(cmd.Disarm(), source="station")
        f.apply_now(cmd.Shutdown(), source="station")
        if self._task is not None:
            try:
                await asyncio.wait_for(self._task, timeout=1.0)
            except (TimeoutError, asyncio.CancelledError):
                self._task.cancel()
        f.link.close()

    def submit(self, command, source="api", reply=None) -> None:
        self.flight.submit(command, source, reply)

    def status(self) -> dict:
        return self.flight.status()

    async def query_status(self, window_ticks: int | None) -> dict:
        return self.flight.status(window_ticks)

    def state(self) -> dict:
        return self.flight.state()

    def describe(self) -> dict:
        return {"mode": "single-process", "up": True}

    def describe_flight(self) -> dict:
        return self.flight.describe()


#: The control process runs one thread that matters (plus the watchdog, both SCHED_FIFO):
#: numerical libraries must not start worker threads of their own at normal priority, which a
#: real-time tick would then wait for behind the ordinary load (their pools are made at import).
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                   "NUMBA_NUM_THREADS": "1"}


class ControlProcessPort(_Port):
    """The flight in a control process of its own, over a SEQPACKET socket."""

    def __init__(self, config):
        super().__init__()
        self.config = config
        self.path = config.socket_path()
        self.proc: subprocess.Popen | None = None  # None when attached to a running one
        self.channel: chan.Channel | None = None
        self.pid: int | None = None
        self.up = False
        self.reattached = False
        self._ids = itertools.count(1)
        self._pending: dict[int, object] = {}
        self._status: dict = {}
        self._state: dict = {}
        self._flight: dict = {}
        self._stopping = False
        self._sock = None
        #: control processes started again after one died, and the task doing it now
        self.restarts = 0
        self.lost_why: str | None = None
        self._lost_at: float | None = None
        self._restarting: asyncio.Task | None = None
        #: the server's copy of the loop's timing samples, and the status request on its way
        self.timing = LoopStats()
        self._query: asyncio.Future | None = None
        self._pinging: asyncio.Task | None = None

    # --- life cycle ------------------------------------------------------------------------
    def launch(self) -> None:
        """Before the server starts: find the control process already flying on this socket, or
        start one, and take its hello (RuntimeError with the reason if it cannot be used)."""
        sock = self._try_connect()
        if sock is None:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "gcs.flight.process", "--socket", str(self.path)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, start_new_session=True,
                env={**os.environ, **SINGLE_THREADED})
            # a fresh interpreter in a session of its own: a Ctrl-C meant for the server, or the
            # server's death, does not stop the vehicle's control; the server tells it to stop
            self.proc.stdin.write(json.dumps(self.config.flight_part()).encode())
            self.proc.stdin.close()
            line = self.proc.stdout.readline().decode(errors="replace").strip()
            if line != "ready":
                self.proc.wait(timeout=START_TIMEOUT_S)
                raise RuntimeError(line.removeprefix("error ") or
                                   f"the control process exited ({self.proc.returncode}) before it was ready")
            sock = self._try_connect()
            if sock is None:
                self._kill()
                raise RuntimeError(f"the control process does not listen on {self.path}")
        else:
            self.reattached = True
        sock.settimeout(10.0)
        try:
            kind, hello = pickle.loads(sock.recv(chan.MAX_MESSAGE))
        except (OSError, EOFError, pickle.UnpicklingError, ValueError) as exc:
            sock.close()
            raise RuntimeError(f"no answer from the control process on {self.path}: {exc}") from None
        sock.setblocking(False)
        if kind != "hello" or hello.get("refused"):
            sock.close()
            raise RuntimeError(hello.get("refused", "the control process did not say hello"))
        if hello["flight"] != self.config.flight_part():
            sock.close()
            raise RuntimeError(f"a control process (pid {hello['pid']}) already flies on {self.path} with "
                               f"another configuration; stop it first (kill {hello['pid']})")
        self.pid = hello["pid"]
        self._flight = hello["describe"]
        self.timing = LoopStats()  # a new process's ticks: a new copy
        self._absorb(hello["status"])
        self._sock = sock

    async def start(self) -> None:
        """Take the channel on the server's event loop (the lifespan of the server)."""
        self._aio = asyncio.get_running_loop()
        if self._sock is None:
            await asyncio.to_thread(self.launch)
        self._attach()
        if self.reattached:
            log.warning("reattached to the control process %d, still flying on %s", self.pid, self.path)

    def _attach(self) -> None:
        sock, self._sock = self._sock, None
        self.channel = chan.Channel(sock)
        self._aio.add_reader(sock.fileno(), self._readable)
        self.up = True
        if self._pinging is None or self._pinging.done():
            self._pinging = self._aio.create_task(self._ping(), name="control-ping")

    async def _ping(self) -> None:
        while not self._stopping:
            c = self.channel
            if self.up and c is not None and not c.closed:
                c.send("ping", 0, None, "station")
            await asyncio.sleep(PING_S)

    def _try_connect(self):
        try:
            return chan.connect(self.path)
        except (FileNotFoundError, ConnectionRefusedError):
            return None

    async def stop(self) -> None:
        """Tell the control process to disarm, go neutral and exit; wait for it."""
        self._stopping = True
        for task in (self._restarting, self._pinging):
            if task is not None and not task.done():
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
        if self.channel is not None and not self.channel.closed:
            self.channel.send("cmd", 0, cmd.Shutdown(), "station")
            self.channel.flush()
        if self.proc is not None:
            try:
                await asyncio.wait_for(asyncio.to_thread(self.proc.wait), 3.0)
            except TimeoutError:
                self._kill()
        elif self.pid is not None:  # reattached: wait for it to go
            for _ in range(60):
                if not pid_alive(self.pid):
                    break
                await asyncio.sleep(0.05)
        self._detach()

    def _kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()

    def _detach(self) -> None:
        if self.channel is not None:
            if self._aio is not None and not self._aio.is_closed():
                try:
                    self._aio.remove_reader(self.channel.sock.fileno())
                except (ValueError, OSError):
                    pass
            self.channel.close()

    # --- messages ----------------------------------------------------------------------------
    def _readable(self) -> None:
        try:
            messages = self.channel.receive()
        except chan.Closed as exc:
            self._lost(str(exc))
            return
        for m in messages:
            kind = m[0]
            if kind == "reply":
                _, rid, reply = m
                if reply[0] == "ok":
                    self._state = reply[2]
                fn = self._pending.pop(rid, None)
                if fn is not None:
                    fn(reply)
            elif kind == bus.STATUS:
                self._absorb(m[1])
            else:
                self.out(kind, m[1])

    def _lost(self, why: str) -> None:
        self._detach()
        was_up, self.up = self.up, False
        for fn in self._pending.values():
            fn(("error", "lost", None, None, None, "the control process is gone"))
        self._pending.clear()
        if was_up and not self._stopping:
            log.critical("control process %s lost: %s", self.pid, why)
            self.lost_why, self._lost_at = why, time.monotonic()
            self.out(bus.LINK_STATE, {"up": False, "why": why, "pid": self.pid})
            self._restarting = self._aio.create_task(self._restart(), name="control-restart")

    async def _restart(self) -> None:
        """A control process that died is replaced at once: a fresh one, which starts disarmed
        (it never resumes the thrust of the one that died). A start that fails is tried again
        after a growing pause (RESTART_BACKOFF_S), each failure reported."""
        old_pid, old_proc = self.pid, self.proc
        old_gains = self._state.get("gains")  # the pilot's tuning, handed to the new process
        if old_proc is not None:  # ours: reap it (it is dead, or its channel broke: make sure)
            if old_proc.poll() is None:
                old_proc.send_signal(signal.SIGKILL)
            await asyncio.to_thread(old_proc.wait)
        elif pid_alive(old_pid):  # a reattached one whose channel broke: it must not fly on unseen
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(old_pid, signal.SIGKILL)
        for attempt in itertools.count():
            if self._stopping:
                return
            self.proc, self.pid, self.reattached = None, None, False
            try:
                await asyncio.to_thread(self.launch)
            except (RuntimeError, OSError, ValueError) as exc:
                pause = RESTART_BACKOFF_S[min(attempt, len(RESTART_BACKOFF_S) - 1)]
                log.error("control process restart %d failed: %s; trying again in %g s", attempt + 1, exc, pause)
                self.out(bus.LINK_STATE, {"up": False, "why": f"restart failed: {exc}", "pid": None,
                                          "retry_in_s": pause})
                await asyncio.sleep(pause)
                continue
            if self._stopping:
                self._kill()
                return
            self._attach()
            self.restarts += 1
            down_s = time.monotonic() - (self._lost_at or time.monotonic())
            self.lost_why = None
            log.warning("control process restarted (pid %d, was %s) after %.2f s", self.pid, old_pid, down_s)
            self.out(bus.LINK_STATE, {"up": True, "restarted": True, "pid": self.pid, "old_pid": old_pid,
                                      "down_s": down_s, "gains": old_gains})
            return

    def submit(self, command, source="api", reply=None) -> None:
        if not self.up or self.channel is None or self.channel.closed:
            if reply is not None:
                reply(("error", "lost", None, None, None, "the control process is not running: "
                                                          "the vehicle is not controlled"))
            return
        rid = next(self._ids)
        if reply is not None:
            self._pending[rid] = reply
        self.channel.send("cmd", rid, command, source)

    def _absorb(self, status: dict) -> None:
        """A status from the control process: its loop timing samples go into the server's copy
        (ticks counted once: each sample is sent once, in order); the rest is kept as sent."""
        status = dict(status)
        self.timing.absorb(status.pop("loop"))
        self._status = status
        self._state = status.get("state", self._state)

    def _with_timing(self, window_ticks: int | None = None) -> dict:
        st = self.timing.summary(window_ticks)
        st["rate_hz"] = self.config.rate_hz
        return {**self._status, "loop": st}

    def status(self) -> dict:
        return self._with_timing()

    async def query_status(self, window_ticks: int | None) -> dict:
        """The status as of the next tick, its percentiles over ``window_ticks`` computed here.
        Requests that arrive while one is on its way share it: however many clients ask, the
        loop answers at most one status request at a time."""
        if self.up:
            if self._query is None or self._query.done():
                self._query = asyncio.ensure_future(self._ask_status())
            with contextlib.suppress(Unavailable):  # gone meanwhile: the last status it sent
                await asyncio.shield(self._query)
        return self._with_timing(window_ticks)

    async def _ask_status(self) -> None:
        """One status request to the loop. Its answer is taken in as it is read, in order with
        the periodic statuses around it (their timing samples follow on from each other)."""
        await self.call(cmd.QueryStatus(), source="station",
                        on_reply=lambda r: self._absorb(r[1]) if r[0] == "ok" else None)

    def state(self) -> dict:
        return self._state

    def describe(self) -> dict:
        return {"mode": "process", "up": self.up, "pid": self.pid, "socket": str(self.path),
                "reattached": self.reattached, "restarts": self.restarts, "lost_why": self.lost_why,
                "channel_dropped": self.channel.dropped if self.channel else 0}

    def describe_flight(self) -> dict:
        return self._flight


def pid_alive(pid: int | None) -> bool:
    """Is process ``pid`` running? (A zombie nobody reaped counts as gone.)"""
    if not pid:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[-1].split()[0] != "Z"
    except OSError:
        return True
