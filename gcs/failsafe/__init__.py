"""Failsafes: what the station does on its own when the link, the pilot or a sensor fails.

- :mod:`~gcs.failsafe.config`: every threshold and action, with defaults and units;
- :mod:`~gcs.failsafe.monitor`: the pure logic, one method per failsafe, on a stepped clock;
- :mod:`~gcs.failsafe.watchdog`: the thread that sends neutral when the loop itself stalls;
- :mod:`~gcs.failsafe.wiring`: the monitor as the control loop's guard.

docs/failsafes.md explains the choices.
"""

from gcs.failsafe.config import FailsafeConfig
from gcs.failsafe.monitor import Decision, FailsafeMonitor, Vitals
from gcs.failsafe.watchdog import LoopWatchdog
from gcs.failsafe.wiring import FlightFailsafes

__all__ = ["Decision", "FailsafeConfig", "FailsafeMonitor", "FlightFailsafes", "LoopWatchdog", "Vitals"]
