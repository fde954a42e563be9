"""The virtual ArduSub vehicle (``gcs device --mavlink``): the simulator behind ArduSub's MAVLink.

:mod:`.vehicle` is the protocol behaviour on vehicle time (no I/O), :mod:`.endpoint` the real-time
loop over TCP or UDP, :mod:`.cli` the command line.
"""

from gcs.devices.ardusub.vehicle import VirtualArduSub

__all__ = ["VirtualArduSub"]
