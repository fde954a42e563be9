"""Failsafes: what the station does on its own when the link, the pilot or a sensor fails.

- :mod:`~gcs.flight.failsafe.config`: every threshold and action, with defaults and units;
- :mod:`~gcs.flight.failsafe.monitor`: the pure logic, one method per failsafe, on a stepped clock;
- :mod:`~gcs.flight.failsafe.watchdog`: the thread that sends neutral when the loop itself stalls;
- :mod:`~gcs.flight.failsafe.wiring`: the monitor as the control loop's guard.

docs/failsafes.md explains the choices.
"""

from gcs.flight.failsafe.config import FailsafeConfig
from gcs.flight.failsafe.monitor import Decision, FailsafeMonitor, Vitals
from gcs.flight.failsafe.watchdog import LoopWatchdog
from gcs.flight.failsafe.wiring import FlightFailsafes

__all__ = ["Decision", "FailsafeConfig", "FailsafeMonitor", "FlightFailsafes", "LoopWatchdog", "Vitals"]
