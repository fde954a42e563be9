"""``gcs device --mavlink`` as a subprocess: what the tests and ``gcs bench mavlink`` start.

Stopping it (SIGINT, as a user's Ctrl-C) makes it print the JSON summary of what it received,
which :meth:`ArduSubProcess.stop` returns.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading

from gcs.offline.bench.launch import ROOT


class ArduSubProcess:
    def __init__(self, endpoint: str, *args: str, timeout: float = 30.0):
        cmd = [sys.executable, "-m", "gcs.cli", "device", "--mavlink", endpoint, *args]
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline().strip()
        if not line:
            self.proc.wait(timeout=timeout)
            raise RuntimeError(f"gcs device --mavlink {endpoint} did not start: {self.proc.stderr.read()}")
        self.address = line  # scheme:host:port actually bound, or serial:PATH
        self.path = line.partition(":")[2] if line.startswith("serial:") else None
        self.port = None if self.path else int(line.rsplit(":", 1)[1])
        self.summary: dict | None = None
        self.log = ""
        # its log is read as it is written: a pipe nobody reads would block the vehicle once
        # full, and a test can look at what the vehicle said while it still runs
        self.lines: list[str] = []
        self._out: list[str] = []
        self._readers = [threading.Thread(target=self._read, args=(f, into), name="device-output", daemon=True)
                         for f, into in ((self.proc.stderr, self.lines), (self.proc.stdout, self._out))]
        for t in self._readers:
            t.start()

    @staticmethod
    def _read(stream, into: list[str]) -> None:
        for line in stream:
            into.append(line.rstrip("\n"))

    def late_wakeups(self) -> list[str]:
        """The vehicle's own "woke N ms after a message fell due" lines so far."""
        return [ln for ln in list(self.lines) if "after a message fell due" in ln]

    def stop(self, timeout: float = 10.0) -> dict:
        """SIGINT, wait, and return the device's summary of what it received."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for t in self._readers:
            t.join(timeout=2.0)
        self.log = "\n".join(self.lines)
        lines = [ln for ln in self._out if ln.startswith("{")]
        self.summary = json.loads(lines[-1]) if lines else None
        return self.summary


class RouterProcess:
    """``python -m gcs.devices.ardusub.router`` with ``endpoints``: its bound ports, and stop()."""

    def __init__(self, *endpoints: str, timeout: float = 30.0):
        cmd = [sys.executable, "-m", "gcs.devices.ardusub.router", *endpoints]
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.addresses = [self.proc.stdout.readline().strip() for _ in endpoints]
        if not all(self.addresses):
            self.proc.kill()
            raise RuntimeError(f"the router did not start: {self.proc.stderr.read()}")
        self.ports = [int(a.rsplit(":", 1)[1]) for a in self.addresses]

    def stop(self, timeout: float = 10.0) -> dict | None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            out, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        lines = [ln for ln in out.splitlines() if ln.startswith("{")]
        return json.loads(lines[-1]) if lines else None
