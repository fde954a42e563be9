"""A Cockpit-like ground station for the tests: a second pilot client on the vehicle's link.

What it does is what Cockpit (BlueOS's ground station, system 255 component 240) does to an
ArduSub once it is connected, reduced to the messages that matter to a station sharing the link:

* HEARTBEAT (MAV_TYPE_GCS) at 1 Hz, from the start;
* on the vehicle's first HEARTBEAT: MAV_CMD_SET_MESSAGE_INTERVAL for ATTITUDE at 16 Hz
  (62 500 us) and SCALED_PRESSURE2 at 2 Hz (500 000 us), targeted at the vehicle;
* neutral MANUAL_CONTROL (x=0, y=0, z=500, r=0, buttons=0, target the vehicle's system id) at
  10 Hz once the vehicle is known, unless ``manual=False`` (heartbeats only).

It sends and reads on one pymavlink ``udpout:`` connection (to the router or a MAVProxy output),
in a thread; :meth:`Cockpit.stop` ends it. ``sent`` and ``received`` count by message type.
"""

from __future__ import annotations

import threading
import time

from gcs.link.mavlink.conventions import mav, mavutil

SYSTEM, COMPONENT = 255, 240
ATTITUDE_INTERVAL_US = 62_500
PRESSURE2_INTERVAL_US = 500_000
MANUAL_PERIOD_S = 0.1
HEARTBEAT_PERIOD_S = 1.0


class Cockpit:
    def __init__(self, url: str, *, manual: bool = True, system: int = SYSTEM, component: int = COMPONENT):
        self.url = url
        self.manual = manual
        self.conn = mavutil.mavlink_connection(url, source_system=system, source_component=component,
                                               dialect="ardupilotmega")
        self.conn.mav.robust_parsing = True
        self.vehicle: int | None = None  # the vehicle's system id, from its first HEARTBEAT
        self.vehicle_component: int | None = None
        self.sent: dict[str, int] = {}
        self.received: dict[str, int] = {}
        self.acks: dict[int, int] = {}  # command -> result, from the vehicle's COMMAND_ACKs
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="cockpit", daemon=True)

    def start(self) -> Cockpit:
        self._thread.start()
        return self

    def stop(self) -> dict:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.conn.close()
        return self.counts()

    def counts(self) -> dict:
        with self._lock:
            return {"sent": dict(self.sent), "received": dict(self.received), "vehicle": self.vehicle,
                    "acks": dict(self.acks)}

    def _send(self, msg) -> None:
        try:
            self.conn.mav.send(msg)
        except OSError:
            return
        with self._lock:
            kind = msg.get_type()
            if kind == "COMMAND_LONG":
                kind = f"COMMAND_LONG:{msg.command}"
            self.sent[kind] = self.sent.get(kind, 0) + 1

    def _interval(self, msg_id: int, us: int) -> None:
        self._send(mav.MAVLink_command_long_message(self.vehicle, self.vehicle_component or 1,
                                                    mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                    msg_id, us, 0, 0, 0, 0, 0))

    def _receive(self, m) -> None:
        kind = m.get_type()
        if kind == "BAD_DATA":
            return
        with self._lock:
            self.received[kind] = self.received.get(kind, 0) + 1
            if kind == "COMMAND_ACK":
                self.acks[m.command] = m.result
        if kind == "HEARTBEAT" and self.vehicle is None and m.type != mav.MAV_TYPE_GCS \
                and m.get_srcComponent() == mav.MAV_COMP_ID_AUTOPILOT1:
            self.vehicle, self.vehicle_component = m.get_srcSystem(), m.get_srcComponent()
            self._interval(mav.MAVLINK_MSG_ID_ATTITUDE, ATTITUDE_INTERVAL_US)
            self._interval(mav.MAVLINK_MSG_ID_SCALED_PRESSURE2, PRESSURE2_INTERVAL_US)

    def _run(self) -> None:
        next_hb = next_manual = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self._send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                         mav.MAV_STATE_ACTIVE, 3))
                next_hb += HEARTBEAT_PERIOD_S
            if self.manual and self.vehicle is not None and now >= next_manual:
                self._send(mav.MAVLink_manual_control_message(self.vehicle, 0, 0, 500, 0, 0))
                next_manual = max(next_manual + MANUAL_PERIOD_S, now)
            wait = min(next_hb, next_manual if self.manual and self.vehicle is not None else next_hb) - time.monotonic()
            try:
                m = self.conn.recv_msg() if wait <= 0 else self._recv(max(0.0, min(wait, 0.05)))
                while m is not None:
                    self._receive(m)
                    m = self.conn.recv_msg()
            except OSError:  # ECONNREFUSED: the peer is not listening yet
                time.sleep(0.01)

    def _recv(self, timeout: float):
        self.conn.select(timeout)
        return self.conn.recv_msg()
