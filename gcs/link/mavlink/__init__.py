"""The MAVLink vehicle link: the station as a ground station of an ArduSub vehicle (BlueROV2).

``gcs run --link mavlink:URL`` flies a vehicle that speaks MAVLink 2 (ardupilotmega dialect,
through pymavlink) with the station's own depth and yaw laws computed topside:

* :mod:`.url`: the ``--link mavlink:...`` forms and their validation;
* :mod:`.conventions`: what station and virtual vehicle agree on about ArduSub (mode numbers,
  frames, the MANUAL_CONTROL scaling, the message intervals asked for);
* :mod:`.transport`: the connection, its reader and writer threads, the parser, reconnection;
* :mod:`.session`: the vehicle's session the reader feeds (heartbeat, arming, parameters, the
  command queue, streams);
* :mod:`.link`: :class:`MavlinkLink`, the :class:`gcs.link.VehicleLink` over the two; what
  the vehicle does on its own that the station must follow (its own disarming) it reports by
  name, and the flight follows it with a command (gcs.flight.commands.vehicle).
"""

from gcs.link.mavlink.url import MAVLINK_FORMS, MavlinkUrl, parse_mavlink_url

__all__ = ["MAVLINK_FORMS", "MavlinkUrl", "parse_mavlink_url"]
