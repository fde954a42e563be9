"""The byte pipes a virtual board serves: the master side of a pseudo-terminal, or a real serial
port.

Both offer the same small interface (``read(timeout)``, ``write(data) -> bool``, ``attached``,
``path``, ``close()``), so the real-time driver does not care which one it has; the pty's
quirks (EIO while no station has it open) stay in here.
"""

from __future__ import annotations

import errno
import fcntl
import os
import select
import termios
import time
import tty


class PtyTransport:
    """The master side of a pseudo-terminal; the station opens the slave.

    Linux reports EIO on the master while no process has the slave open. Nothing is written
    then: the kernel would buffer it, and a station opening the port later would first read
    seconds-old frames.
    """

    def __init__(self, master_fd: int, slave_path: str):
        self.fd = master_fd
        self.path = slave_path
        self.attached = False
        fl = fcntl.fcntl(master_fd, fcntl.F_GETFL)
        fcntl.fcntl(master_fd, fcntl.F_SETFL, fl | os.O_NONBLOCK)

    @classmethod
    def open(cls) -> PtyTransport:
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no line editing: a byte pipe, like a UART
        attrs = termios.tcgetattr(slave)
        attrs[3] &= ~termios.ECHO
        termios.tcsetattr(slave, termios.TCSANOW, attrs)
        path = os.ttyname(slave)
        os.close(slave)
        return cls(master, path)

    def read(self, timeout: float) -> bytes:
        if not self.attached:
            # select() reports a master without a slave as readable at once; poll gently
            try:
                data = os.read(self.fd, 4096)
                self.attached = True
                return data
            except BlockingIOError:
                self.attached = True
                return b""
            except OSError as exc:
                if exc.errno != errno.EIO:
                    raise
                time.sleep(min(timeout, 0.01))
                return b""
        r, _, _ = select.select([self.fd], [], [], max(0.0, timeout))
        if not r:
            return b""
        try:
            return os.read(self.fd, 4096)
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            self.attached = False  # the station closed the port
            return b""

    def write(self, data: bytes) -> bool:
        if not self.attached:
            return False
        try:
            os.write(self.fd, data)
            return True
        except BlockingIOError:
            return False  # the station is not reading: drop, as a UART would overrun
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            self.attached = False
            return False

    def close(self) -> None:
        os.close(self.fd)


class SerialTransport:
    """A real serial port through pyserial."""

    def __init__(self, port: str, baud: int):
        import serial

        self.path = port
        self.attached = True
        self.port = serial.serial_for_url(port, baudrate=baud, timeout=0.005, write_timeout=0.1)

    def read(self, timeout: float) -> bytes:
        return self.port.read(self.port.in_waiting or 1)

    def write(self, data: bytes) -> bool:
        import serial

        try:
            self.port.write(data)
            return True
        except serial.SerialTimeoutException:
            return False

    def close(self) -> None:
        self.port.close()
