"""The control process: the flight (:mod:`gcs.flight.flight`) alone in an interpreter of its own.

Started by the server (:class:`gcs.server.control_port.ControlProcessPort`) as ``python -m
gcs.flight.process --socket PATH`` with the flight part of the station's configuration on its
standard input. It shares no interpreter lock with the web server, the 3D view, the recorder,
exports or replay, and asks the OS for what a real-time loop needs (:func:`realtime`): FIFO
scheduling at a modest priority, its memory locked, and the garbage collector kept out of the
tick (frozen after start-up, collected in the time left after a tick).

It serves one server at a time on a SEQPACKET socket. Between ticks it accepts a server,
reads the commands that arrived (applied at the start of the next tick), and sends what the
tick produced. If the server goes away, the flight goes on under the no-pilot failsafe, and a
restarted server reattaches; left without any server for ``orphan_timeout_s`` it disarms and
exits.
A ``Shutdown`` command, or SIGTERM, disarms, commands neutral and exits.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import gc
import json
import logging
import os
import signal
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any

from gcs.flight import commands as cmd
from gcs.flight.build import build_flight
from gcs.shared import bus
from gcs.shared import channel as chan
from gcs.shared.clock import WallClock

log = logging.getLogger("gcs.control")

FIFO_PRIORITY = 10
STATUS_PERIOD_S = 0.25
#: A server that has sent nothing for this long (it pings every gcs.server.control_port.PING_S) has
#: stopped reading: hung, or stopped. The flight treats it as no pilot until it is heard again.
SERVER_SILENT_S = 1.0
#: Messages of the flight while no server is attached, handed to the next one per tick after
#: each tick's own (so the handover never costs a tick more than its time left).
HANDOVER_PER_IDLE = 200
#: Seconds of flight kept for the next server beyond the orphan timeout (after which it stops).
KEEP_MARGIN_S = 10.0
MCL_CURRENT, MCL_FUTURE = 1, 2


def realtime(priority: int = FIFO_PRIORITY) -> dict[str, Any]:
    """Ask for SCHED_FIFO and locked memory; say what was granted and, if not, why.
    ``GCS_REALTIME=0`` in the environment asks for neither (the benchmark's comparison)."""
    out: dict[str, Any] = {"realtime": False, "scheduler": "SCHED_OTHER", "priority": 0, "memory_locked": False}
    if os.environ.get("GCS_REALTIME") == "0":
        return {**out, "why": "not asked for (GCS_REALTIME=0)"}
    why = []
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        out.update(realtime=True, scheduler="SCHED_FIFO", priority=priority)
    except (OSError, AttributeError) as exc:
        why.append(f"SCHED_FIFO refused ({getattr(exc, 'strerror', None) or exc})")
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
            out["memory_locked"] = True
        else:
            why.append(f"mlockall refused ({os.strerror(ctypes.get_errno())})")
    except OSError as exc:
        why.append(f"mlockall unavailable ({exc})")
    if why:
        out["why"] = "; ".join(why)
    return out


class ControlProcess:
    def __init__(self, part: dict[str, Any], socket_path: Path) -> None:
        self.part = part
        self.path = socket_path
        self.channel: chan.Channel | None = None
        self.flight = build_flight(part, WallClock(), self._out)
        self.listener = chan.listen(socket_path)
        self.orphan_since: float | None = time.monotonic()
        self.orphan_timeout_s = float(part.get("orphan_timeout_s", 30.0))
        self._next_status = 0.0
        self._ticks = 0
        self._served = False  # a server was attached before
        self.dropped = 0  # telemetry the servers before this one did not read in time
        #: what the flight produced while no server was attached (events, alarms, commands, and
        #: the telemetry as TELEMETRY_ALONE, which the next server records but does not show), in
        #: order, handed over when a server attaches: the dive holds what was flown meanwhile
        keep = int((self.orphan_timeout_s + KEEP_MARGIN_S) * float(part.get("rate_hz", 20.0))) + 1000
        self.unsent: deque[tuple[str, object]] = deque(maxlen=min(keep, 200_000))
        self._heard = time.monotonic()  # the last message from the server (any: it pings)
        self._silent = False  # that was too long ago: the flight has no pilot meanwhile
        self._told_presence = False  # what the server last said of its pilot
        self._dropped_at_silence = 0  # the channel's dropped count when the server fell silent
        loop = self.flight.loop
        self._apply = self.flight.apply_pending
        loop.before_tick = self._before_tick

    # --- channel ------------------------------------------------------------------------------
    def _out(self, topic: str, payload: object) -> None:
        if self.channel is None:  # kept for the next server: what happened meanwhile
            if topic == bus.TELEMETRY:
                self.unsent.append((bus.TELEMETRY_ALONE, payload))
            elif topic not in chan.DROPPABLE:
                self.unsent.append((topic, payload))
        elif self.unsent:  # behind what is still being handed over (_hand_over), in order
            if topic != bus.STATUS:
                self.unsent.append((topic, payload))
        else:
            self.channel.send(topic, payload)

    def _accept(self) -> None:
        try:
            sock, _ = self.listener.accept()
        except (BlockingIOError, InterruptedError):
            return
        try:
            chan.check_peer(sock)  # before anything is read from it
        except chan.Untrusted as exc:
            log.warning("%s", exc)
            sock.close()
            return
        chan.tune(sock)
        new = chan.Channel(sock)
        if self.channel is not None:
            new.send("hello", {"refused": f"the control process {os.getpid()} already has a server"})
            new.close()
            return
        self.channel = new
        self.orphan_since = None
        self._heard = time.monotonic()
        self._silent = False
        f = self.flight
        new.send("hello", {"pid": os.getpid(), "flight": self.part, "describe": f.describe(),
                           "status": f.status(raw=True)})
        if self._served:  # while unsent holds anything, what follows queues up behind it
            alone = sum(1 for topic, _ in self.unsent if topic == bus.TELEMETRY_ALONE)
            f.record_event("server_attached", "a station server reattached to the control process"
                           + (f"; the {alone} samples flown without one are in its dive" if alone else ""))
        self._served = True

    def _receive(self) -> None:
        c = self.channel
        if c is None:
            return
        try:
            messages = c.receive()
        except chan.Closed as exc:
            self._server_gone(str(exc))
            return
        if messages:
            self._heard = time.monotonic()
            if self._silent:
                self._silent = False
                self.flight.submit(cmd.PilotPresence(connected=self._told_presence), "station")
                self.flight.record_event("server_heard", "the station server is heard again; "
                                         f"{c.dropped - self._dropped_at_silence} samples it did not read "
                                         "meanwhile are not in its dive")
        for kind, rid, command, source in messages:
            if kind != "cmd":
                continue  # a ping
            if isinstance(command, cmd.PilotPresence):
                self._told_presence = command.connected
            reply = None if rid == 0 else (lambda r, rid=rid: self._reply(rid, r))
            self.flight.submit(command, source, reply)

    def _reply(self, rid: int, r: tuple[Any, ...]) -> None:
        if self.channel is not None:
            self.channel.send("reply", rid, r)

    def _server_gone(self, why: str) -> None:
        if self.channel is not None:
            self.dropped += self.channel.dropped
            self.channel.close()
        self.channel = None
        self.orphan_since = time.monotonic()
        f = self.flight
        f.submit(cmd.PilotPresence(connected=False), "station")
        f.record_event("server_lost", f"the station server went away ({why}): flying on, "
                                      "no pilot connected", "warning")

    # --- the loop's hooks ---------------------------------------------------------------------
    def _before_tick(self) -> None:
        self._accept()
        self._receive()
        self._apply()

    def _idle(self, next_deadline: float) -> None:
        """After a tick, before the next deadline: channel upkeep, status, bounded GC."""
        f = self.flight
        now = time.monotonic()
        if self.channel is not None and not self._silent and now - self._heard > SERVER_SILENT_S:
            # not closed, but not reading either (hung, stopped): nobody is flying the vehicle
            self._silent = True
            self._dropped_at_silence = self.channel.dropped
            f.submit(cmd.PilotPresence(connected=False), "station")
            f.record_event("server_silent", f"the station server has sent nothing for {now - self._heard:.1f} s "
                           "(hung or stopped?): flying on, no pilot connected", "warning")
        if self.channel is not None:
            if self.unsent:
                self._hand_over(next_deadline)
            if now >= self._next_status:
                self._next_status = now + STATUS_PERIOD_S
                f.realtime["telemetry_dropped"] = self.dropped + self.channel.dropped
                self.channel.send(bus.STATUS, f.status(raw=True))
            self.channel.flush()
            if self.channel.closed:
                self._server_gone("closed")
        elif self.orphan_since is not None and now - self.orphan_since > self.orphan_timeout_s:
            # no station at all for that long: nobody can see or fly the vehicle; stop the
            # thrusters (a disarmed vehicle rises on its own buoyancy) and go
            log.warning("no station server for %.0f s: disarming and exiting", self.orphan_timeout_s)
            f.apply_now(cmd.Disarm(), source="station")
            f.loop.stop()
        self._ticks += 1
        left = next_deadline - time.monotonic()
        if left > 0.004:
            gc.collect(0)
            if self._ticks % 200 == 0 and left > 0.010:
                gc.collect(1)

    def _hand_over(self, next_deadline: float) -> None:
        """Part of what was produced with no server attached, in order, to the new one: at most
        HANDOVER_PER_IDLE messages, and none once the tick's time left is short."""
        c = self.channel
        if c is None:  # (called with a server attached)
            return
        for _ in range(HANDOVER_PER_IDLE):
            if not self.unsent or next_deadline - time.monotonic() < 0.004:
                break
            c.send(*self.unsent.popleft())

    def run(self) -> int:
        f = self.flight
        f.realtime = realtime()
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server decides when to stop
        signal.signal(signal.SIGTERM, lambda *_: f.submit(cmd.Shutdown(), "station"))
        gc.collect()
        gc.freeze()
        gc.disable()
        f.failsafes.watchdog.start()
        try:
            f.loop.run_blocking(idle=self._idle)
        finally:
            f.failsafes.watchdog.stop()
            f.core.disarm()
            f.link.close()
            if self.channel is not None:
                f.record_event("control_stopped", "control process stopped: disarmed, neutral thrust")
                self.channel.flush()
                self.channel.close()
            self.listener.close()
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass
        return 0


def warm_imports() -> None:
    """Every command class, and everything their ``apply`` uses: the package imports it all
    (gcs.flight.commands), so no command imports anything on the loop's thread (the MAVLink ones bring
    pymavlink, about 70 ms)."""
    import gcs.flight.commands  # noqa: F401


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="gcs.flight.process")
    p.add_argument("--socket", required=True, type=Path)
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    from sim.dynamics import warm_up

    warm_up()
    warm_imports()
    part = json.loads(sys.stdin.read())
    try:
        process = ControlProcess(part, args.socket)
    except Exception as exc:  # the server prints it as its own start-up error
        print(f"error {exc}", flush=True)
        return 2
    print("ready", flush=True)  # listening: the server may connect
    return process.run()


if __name__ == "__main__":
    sys.exit(main())
