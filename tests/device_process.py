"""Start `gcs device --pty` the way a user does, read the path it prints, stop it by its PID."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gcs.link import protocol as proto

ROOT = Path(__file__).resolve().parents[1]


class DeviceProcess:
    def __init__(self, *args: str, symlink: str | None = None, timeout: float = 20.0):
        cmd = [sys.executable, "-m", "gcs.cli", "device", "--pty", *args]
        if symlink:
            cmd += ["--symlink", symlink]
        self._err = tempfile.NamedTemporaryFile("w+", prefix="gcs-device-", suffix=".log", delete=False)
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=self._err, text=True)
        deadline = time.monotonic() + timeout
        while True:
            r, _, _ = select.select([self.proc.stdout], [], [], max(0.0, deadline - time.monotonic()))
            if r:
                self.path = self.proc.stdout.readline().strip()
                break
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self._fail("gcs device printed no path")
        if not self.path:
            self._fail("gcs device exited")
        self.ready_at = time.monotonic()  # same clock as the station's events' station_time

    def _fail(self, what: str) -> None:
        """Stop the process and raise with its log, read before stop() removes the file."""
        log = self.log()
        self.stop()
        raise RuntimeError(f"{what}: {log}")

    def log(self) -> str:
        self._err.flush()
        return Path(self._err.name).read_text()

    def kill(self) -> float:
        """SIGKILL: the port vanishes as when a USB cable is pulled. Returns the time the signal was
        sent: nothing can see the device gone before it, and the station may well see it before
        this process has reaped the dead one (on a busy machine, by a tenth of a second)."""
        sent = time.monotonic()
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        return sent

    def stop(self, timeout: float = 5.0) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc.stdout.close()
        self._err.close()
        os.unlink(self._err.name)


def read_messages(port, until, timeout: float = 5.0, decoder: proto.StreamDecoder | None = None):
    """Messages read from a pyserial port, up to and including the first ``until(msg)``."""
    decoder = decoder or proto.StreamDecoder()
    out = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for msg in decoder.feed(port.read(port.in_waiting or 1)):
            out.append(msg)
            if until(msg):
                return out
    raise AssertionError(f"no matching message in {timeout} s; got {out[-5:]}")
