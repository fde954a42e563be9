"""The virtual vehicle board (`gcs device`): the simulator behind the serial protocol.

It lets the whole hardware path (pyserial, framing, handshake, watchdogs, reconnection) run
without hardware: ``gcs device --pty`` creates a pseudo-terminal and prints the path a station
opens (``gcs run --link serial:PATH``); ``gcs device --port /dev/ttyUSB0`` serves a real port.

It behaves as docs/protocol.md asks of a board, with real-time timing:

* 0x00 then Hello at boot; Hello in reply to each station Hello, which also resets the accepted
  ThrusterCommand sequence number. Commands are only accepted after a compatible Hello.
* SensorSample at the vehicle's sensor rate (20 Hz for the L2ROV), Heartbeat at 5 Hz, Status at
  2 Hz and at once on any change. Output is paced as a 115200-baud line would carry it (a pty
  has no baud rate of its own), so each frame arrives its line time after it was sent.
* The thruster watchdog: a command is held for at most 0.5 s of vehicle time; then the thrust
  is zero and Status carries ``WATCHDOG_TRIPPED`` and ``FAILSAFE`` until the next valid
  command. Those two bits are the board's report that the applied thrust is zero; the device
  also logs each change on stderr with its vehicle time.

Physics runs in steps of at most 10 ms, so a command takes effect within 10 ms of its arrival
(zero-order hold, as an ESC does), and sensor samples fall on an exact grid of vehicle time.

The package is split by job:

* :mod:`gcs.devices.board.faults`: :class:`Faults`, vehicle-side failures to inject (leak, a failing
  depth sensor, battery sag, a board that goes silent), shared with the simulator link's tests;
* :mod:`gcs.devices.board.board`: :class:`VirtualVehicle`, the protocol state machine around the
  simulator; no I/O, no clock (a foreign protocol version is one of its parameters);
* :mod:`gcs.devices.board.transports`: the pseudo-terminal and the real serial port;
* :mod:`gcs.devices.board.realtime`: :func:`serve`, which drives the state machine in real time over a
  transport, and :class:`PacedWriter`, which paces its output at the line rate;
* :mod:`gcs.devices.board.cli`: the ``gcs device`` options and entry point.
"""

from __future__ import annotations

from gcs.devices.board.board import CAPABILITIES, WATCHDOG_S, VirtualVehicle
from gcs.devices.board.faults import NO_FAULTS, Faults
from gcs.devices.board.realtime import PacedWriter, serve
from gcs.devices.board.transports import PtyTransport, SerialTransport

__all__ = [
    "CAPABILITIES",
    "NO_FAULTS",
    "WATCHDOG_S",
    "Faults",
    "PacedWriter",
    "PtyTransport",
    "SerialTransport",
    "VirtualVehicle",
    "serve",
]
