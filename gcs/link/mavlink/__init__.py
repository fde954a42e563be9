"""The MAVLink vehicle link: the station as a ground station of an ArduSub vehicle (BlueROV2).

``gcs run --link mavlink:URL`` flies a vehicle that speaks MAVLink 2 (ardupilotmega dialect,
through pymavlink) with the station's own depth and yaw laws computed topside:

* :mod:`.url`: the ``--link mavlink:...`` forms and their validation;
* :mod:`.ardusub`: what station and virtual vehicle agree on about ArduSub (mode numbers,
  frames, the MANUAL_CONTROL scaling, the message intervals asked for);
* :mod:`.link`: :class:`MavlinkLink`, the :class:`gcs.link.VehicleLink` over pymavlink;
* :mod:`.commands`: what the vehicle reports that changes the station's state (its own
  disarming), as commands applied by the loop.
"""

from gcs.link.mavlink.url import MAVLINK_FORMS, MavlinkUrl, parse_mavlink_url

__all__ = ["MAVLINK_FORMS", "MavlinkUrl", "parse_mavlink_url"]
