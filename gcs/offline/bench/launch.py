"""Start `gcs run` the way a user does, on free loopback ports, and stop it by its PID.

The loop benchmark and the test suite both need a real station in its own process: measured
end to end (the loop benchmark) or driven over its REST API and websocket (the tests). This is
the one place that knows how to start one, wait for its health check, and stop it again, so the
two cannot drift apart in how they launch it.
"""

from __future__ import annotations

import os
import secrets
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

#: The directory holding the ``gcs`` package (the repository root in a checkout). Stations are
#: started with this as their working directory, so ``python -m gcs.cli`` runs this very code.
ROOT = Path(__file__).resolve().parents[3]


def free_port() -> int:
    """A loopback TCP port that was free a moment ago (the kernel's choice)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: How many free ports a station is tried on before its start counts as failed.
PORT_ATTEMPTS = 3


class PortTaken(RuntimeError):
    """The station could not bind the port it was given: another process took it first."""


class StationProcess:
    """`gcs run` as a subprocess on free loopback ports, with its own pilot and observer tokens.

    Extra ``args`` go to `gcs run` unchanged. ``view`` starts the 3D view on a free port (else
    ``--no-view``), ``foxglove`` the Foxglove port on a free port (else ``--no-foxglove``: never
    Foxglove's default port, which another station may hold); ``time_scale`` is the simulated
    world's speed. The station's output goes to ``log_path`` (read it with :meth:`output`).
    ``client`` is an httpx client carrying the pilot token. The constructor returns once the
    health check answers.
    """

    def __init__(self, *args: str, view: bool = False, time_scale: float = 1.0, timeout: float = 30.0,
                 foxglove: bool = False):
        self.foxglove = foxglove
        self.token = f"pilot-{secrets.token_hex(8)}"
        self.observer_token = f"observer-{secrets.token_hex(8)}"
        for attempt in range(1, PORT_ATTEMPTS + 1):
            try:
                self._start(args, view=view, time_scale=time_scale, timeout=timeout)
                return
            except PortTaken:
                # a free port is free only until someone binds it: another process (a parallel
                # test worker, a client's outgoing connection) took it before the station did
                if attempt == PORT_ATTEMPTS:
                    raise

    def _start(self, args, *, view: bool, time_scale: float, timeout: float) -> None:
        self.port = free_port()
        cmd = [sys.executable, "-m", "gcs.cli", "run", "--port", str(self.port),
               "--time-scale", str(time_scale), "--token", self.token,
               "--observer-token", self.observer_token, *args]
        self.viser_port: int | None = None
        if view:
            self.viser_port = free_port()
            cmd += ["--viser-port", str(self.viser_port)]
        else:
            cmd += ["--no-view"]
        self.foxglove_port: int | None = None
        if self.foxglove:
            self.foxglove_port = free_port()
            cmd += ["--foxglove-port", str(self.foxglove_port)]
        elif "--foxglove-port" not in args:
            cmd += ["--no-foxglove"]
        self.log_path = Path(os.environ.get("TMPDIR", "/tmp")) / f"gcs-station-{self.port}.log"
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=self._log, stderr=subprocess.STDOUT)
        self.url = f"http://127.0.0.1:{self.port}"
        self.client = httpx.Client(base_url=self.url, timeout=5.0,
                                   headers={"Authorization": f"Bearer {self.token}"})
        deadline = time.monotonic() + timeout
        while True:
            if self.proc.poll() is not None:
                self.stop()
                out = self.output()
                if "address already in use" in out.lower():
                    raise PortTaken(out)
                raise RuntimeError(f"gcs run exited: {out}")
            try:
                if self.client.get("/api/v1/health").status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"gcs run did not answer: {self.output()}")
            time.sleep(0.05)

    def ws_url(self, role: str = "observer", name: str | None = None) -> str:
        """The websocket URL with a token; clients that only watch connect as observers, so they
        never take the control lease from the REST client that commands."""
        token = self.token if role == "pilot" else self.observer_token
        return f"ws://127.0.0.1:{self.port}/api/v1/ws?token={token}" + (f"&name={name}" if name else "")

    def page_url(self, path: str = "/") -> str:
        """A dashboard page, signed in with the pilot token (the way `gcs run` prints it)."""
        return f"{self.url}{path}?token={self.token}"

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def wait_for(self, predicate, timeout: float = 20.0, poll: float = 0.05):
        """Poll the telemetry until predicate(sample) holds; return that sample."""
        deadline = time.monotonic() + timeout
        last = None
        while time.monotonic() < deadline:
            last = self.client.get("/api/v1/telemetry").json()
            if predicate(last):
                return last
            time.sleep(poll)
        raise AssertionError(f"condition not met in {timeout} s; last sample {last}")

    def stop(self, sig=signal.SIGTERM, timeout: float = 10.0) -> float:
        """Signal the process and wait; returns how long it took to exit."""
        self.client.close()
        t0 = time.monotonic()
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return time.monotonic() - t0
