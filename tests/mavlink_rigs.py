"""End-to-end rigs: the virtual ArduSub and the station with something between them, as on a
BlueOS vehicle.

* :class:`RouterRig`: vehicle -> :class:`gcs.devices.ardusub.router.Router` (BlueOS's mavlink-router's
  rule, in this process) -> the station, plus optionally a Cockpit-like second ground station
  (:class:`tests.cockpit.Cockpit`) on its own router endpoint.
* :class:`MavproxyRig`: vehicle -> a real MAVProxy (headless, its default settings, so
  ``streamrate`` 4) -> the station.

Both offer the helpers of ``tests/test_mavlink.py``'s ``Rig`` (``status()``, ``link()``,
``tel()``, ``events(code)``, ``up()``, ``after(seconds)``) and ``stop()``, which stops every
process and thread it started, even when one of them fails to stop, and returns the vehicle's
summary. A constructor that fails part-way stops what it had started before raising.
"""

from __future__ import annotations

import functools
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

from gcs.devices.ardusub.process import ArduSubProcess
from gcs.devices.ardusub.router import Router
from gcs.offline.bench.launch import StationProcess
from tests.cockpit import Cockpit
from tests.test_serial_link import wait

RATE = 50.0
STATION_ARGS = ("--vehicle", "bluerov2", "--rate", f"{RATE:g}", "--battery-min", "14")
MAVPROXY = Path(sys.executable).with_name("mavproxy.py")


@functools.cache
def realtime_prefix() -> tuple[str, ...]:
    """``chrt -f 3`` where the OS grants it (CI runs as root), else nothing. MAVProxy stands for
    a router on the vehicle's companion computer or the pilot's own laptop, which the station's
    load never reaches; on these two shared cores, with tuning jobs and browsers of other tests
    beside it, it gets the real-time class the virtual vehicle and the control loop already ask
    for, so that what the test measures is the router's behaviour and not this machine's."""
    chrt = shutil.which("chrt")
    if chrt is None or subprocess.run([chrt, "-f", "3", "true"], capture_output=True).returncode != 0:
        return ()
    return (chrt, "-f", "3")


def free_udp_port() -> int:
    """A loopback UDP port that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class StationView:
    """What a test asks of a station flying a MAVLink vehicle (``self.station``), over its REST API."""

    station: StationProcess

    @property
    def api(self):
        return self.station.client

    def status(self):
        return self.api.get("/api/v1/status").json()

    def link(self):
        return self.status()["link"]

    def tel(self):
        return self.api.get("/api/v1/telemetry").json()

    def events(self, code=None):
        return [e for e in self.api.get("/api/v1/events").json() if code is None or e["code"] == code]

    def up(self, timeout: float = 30.0):
        """The station connected, its streams set and the parameters read: that link()."""
        return wait(lambda: (lk := self.link())["ok"] and lk["streams"]["acks"] and lk["params"]["state"] == "done"
                    and self.tel() and lk, timeout=timeout, what="vehicle connected, streams set, parameters read")

    def after(self, seconds):
        """The telemetry once ``seconds`` of vehicle time have passed from now."""
        t0 = self.tel()["t"]
        return wait(lambda: (s := self.tel())["t"] >= t0 + seconds - 1e-6 and s, timeout=seconds * 4 + 10,
                    what=f"{seconds} s of vehicle time")

    def full_authority(self) -> dict | None:
        """A fresh vehicle flies at the firmware's pilot gain 0.5: bring it to 1, as the pilot does
        with the dashboard's "Full authority" (the station presses gain_inc); the plan it answered."""
        self.up()
        plan = None
        if self.link()["authority"]["pilot_gain"] != 1.0:
            r = self.api.post("/api/v1/vehicle/authority")
            assert r.status_code == 200, r.text
            plan = r.json()
        wait(lambda: self.link()["authority"]["pilot_gain"] == 1.0, what="the vehicle at pilot gain 1")
        return plan


class _Rig(StationView):
    """The station-side helpers, and a stop() that runs every stopper it was given."""

    device: ArduSubProcess

    def __init__(self):
        self._stoppers: list[tuple[str, object]] = []  # (name, callable), stopped in reverse order
        self.summary: dict | None = None
        self.stop_errors: list[str] = []
        self._stopped = False

    def _started(self, name: str, stopper) -> None:
        self._stoppers.append((name, stopper))

    def stop(self) -> dict | None:
        """Stop everything started (last started first); return the vehicle's summary. Errors of
        one stopper do not keep the others from running; they are in ``stop_errors``."""
        if self._stopped:
            return self.summary
        self._stopped = True
        while self._stoppers:
            name, stopper = self._stoppers.pop()
            try:
                result = stopper()
                if name == "device":
                    self.summary = result
            except Exception as exc:  # noqa: BLE001 - every process must still be stopped
                self.stop_errors.append(f"{name}: {exc!r}")
        return self.summary

    def _fail_safe_init(self, build) -> None:
        try:
            build()
        except BaseException:
            self.stop()
            raise


class RouterRig(_Rig):
    """vehicle <- Router -> station (+ a Cockpit-like client).

    The router has one ``udpin`` endpoint per party, in this order: ``vehicle`` (the vehicle is
    started with ``--mavlink udpout:127.0.0.1:<its port>``, as BlueOS's autopilot link), then
    ``station`` (``gcs run --link mavlink:udpout:127.0.0.1:<its port>``: the router answers the
    station's socket, as mavlink-router's server endpoints do), then ``cockpit`` when asked for.
    ``device_args`` go to ``gcs device`` unchanged; ``station_args`` are added to `gcs run`'s.

    ``cockpit``: start a :class:`Cockpit` on its own endpoint once the station answers its health
    check (``cockpit_manual=False``: heartbeats only; ``cockpit_first=True``: before the station);
    ``cockpit_later``: make its endpoint only, for :meth:`join_cockpit` mid-dive.
    """

    def __init__(self, *device_args: str, cockpit: bool = False, cockpit_manual: bool = True,
                 cockpit_first: bool = False, cockpit_later: bool = False, station_args: tuple[str, ...] = (),
                 timeout: float = 120.0):
        super().__init__()
        self.cockpit: Cockpit | None = None
        self.router: Router | None = None
        self.names = ["vehicle", "station"] + (["cockpit"] if cockpit or cockpit_later else [])

        def build():
            self.router = Router(["udpin:127.0.0.1:0"] * len(self.names))
            self._started("router", self.router.stop)
            self.router.start()
            self.port = dict(zip(self.names, self.router.ports, strict=True))
            self.device = ArduSubProcess(f"udpout:127.0.0.1:{self.port['vehicle']}", *device_args)
            self._started("device", self.device.stop)
            if cockpit and cockpit_first:
                self._start_cockpit(cockpit_manual)
            self.url = f"mavlink:udpout:127.0.0.1:{self.port['station']}"
            self.station = StationProcess(*STATION_ARGS, "--link", self.url, *station_args, timeout=timeout)
            self._started("station", self.station.stop)
            if cockpit and not cockpit_first:
                self._start_cockpit(cockpit_manual)

        self._fail_safe_init(build)

    def join_cockpit(self, manual: bool = True) -> None:
        """The Cockpit-like client connects now (``cockpit_later=True`` made its endpoint)."""
        self._start_cockpit(manual)

    def _start_cockpit(self, manual: bool) -> None:
        self.cockpit = Cockpit(f"udpout:127.0.0.1:{self.port['cockpit']}", manual=manual)
        self._started("cockpit", self.cockpit.stop)
        self.cockpit.start()

    def routed(self) -> dict[str, dict]:
        """The router's counts by party: ``{"vehicle": {"received": ..., "sent": ...,
        "received_by_type": {...}, "sent_by_type": {...}, "systems": ["1/1"], ...}, ...}``."""
        return dict(zip(self.names, self.router.counts(), strict=True))


class MavproxyRig(_Rig):
    """vehicle <- MAVProxy -> station, MAVProxy headless with its default settings.

    The vehicle sends to MAVProxy's master ``udpin:127.0.0.1:P`` (``--mavlink udpout:...:P``);
    MAVProxy's ``--out=udpout:127.0.0.1:Q`` sends to the station listening on
    ``--link mavlink:udpin:127.0.0.1:Q``. MAVProxy runs with ``--daemon`` (no shell, no console,
    no map), its default modules and streamrate (4), in a temporary directory that is its working
    directory, ``--state-basedir`` and ``HOME`` (its logs and ``~/.mavproxy`` go there, and no
    user's ``.mavinit.scr`` runs). ``mavproxy_args`` are added to its command line.
    """

    def __init__(self, *device_args: str, mavproxy_args: tuple[str, ...] = (), station_args: tuple[str, ...] = (),
                 timeout: float = 120.0):
        super().__init__()
        self.tmp = Path(tempfile.mkdtemp(prefix="gcs-mavproxy-"))
        self._started("tmp", lambda: shutil.rmtree(self.tmp, ignore_errors=True))
        self.master_port, self.out_port = free_udp_port(), free_udp_port()
        self.mavproxy_log = self.tmp / "mavproxy.out"

        def build():
            cmd = [*realtime_prefix(), sys.executable, str(MAVPROXY), f"--master=udpin:127.0.0.1:{self.master_port}",
                   f"--out=udpout:127.0.0.1:{self.out_port}", "--daemon", f"--state-basedir={self.tmp}",
                   *mavproxy_args]
            env = {**os.environ, "HOME": str(self.tmp), "PYTHONUNBUFFERED": "1"}
            env.pop("DISPLAY", None)
            self._log = open(self.mavproxy_log, "w")
            self.mavproxy = subprocess.Popen(cmd, cwd=self.tmp, env=env, stdin=subprocess.DEVNULL,
                                             stdout=self._log, stderr=subprocess.STDOUT)
            self._started("mavproxy", self._stop_mavproxy)
            self.device = ArduSubProcess(f"udpout:127.0.0.1:{self.master_port}", *device_args)
            self._started("device", self.device.stop)
            self.url = f"mavlink:udpin:127.0.0.1:{self.out_port}"
            self.station = StationProcess(*STATION_ARGS, "--link", self.url, *station_args, timeout=timeout)
            self._started("station", self.station.stop)

        self._fail_safe_init(build)

    def mavproxy_output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.mavproxy_log.read_text(errors="replace")

    def _stop_mavproxy(self, timeout: float = 10.0) -> int:
        """SIGTERM (MAVProxy's clean shutdown), then SIGKILL; its exit code."""
        p = self.mavproxy
        try:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(timeout=timeout)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        finally:
            self.mavproxy_text = self.mavproxy_output()
            self._log.close()
        return p.returncode

    def wait_mavproxy(self, text: str, timeout: float = 20.0) -> str:
        """Wait until MAVProxy's output contains ``text``; its output."""
        def seen():
            if self.mavproxy.poll() is not None:
                raise AssertionError(f"MAVProxy exited ({self.mavproxy.returncode}): {self.mavproxy_output()}")
            return text in (out := self.mavproxy_output()) and out
        return wait(seen, timeout=timeout, poll=0.05, what=f"MAVProxy saying {text!r}")
