"""``--link mavlink:URL``: the connection strings a MAVLink user already knows, checked once.

The forms are pymavlink's own (``udpin:``, ``udpout:``, ``tcp:``) plus ``serial:PATH?baud=N``,
so a BlueOS endpoint, a SITL instance or ``gcs device --mavlink`` is reached with the string
its documentation gives. Everything is validated before the station starts: a wrong value is a
:class:`sim.errors.RangeError` naming the field, the value and what is allowed (``gcs run``
prints it and exits with code 2).
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass

from sim.errors import RangeError

MAVLINK_FORMS = ("mavlink:udpin:HOST:PORT, mavlink:udpout:HOST:PORT, mavlink:tcp:HOST:PORT, "
                 "mavlink:serial:PATH[?baud=N]")
SCHEMES = ("udpin", "udpout", "tcp", "serial")
MAVLINK_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600, 1500000)
DEFAULT_BAUD = 115200


@dataclass(frozen=True)
class MavlinkUrl:
    """One parsed endpoint. ``device`` is the string pymavlink's ``mavlink_connection`` takes."""

    scheme: str  # udpin | udpout | tcp | serial
    host: str = ""
    port: int = 0
    path: str = ""
    baud: int = DEFAULT_BAUD

    @property
    def device(self) -> str:
        if self.scheme == "serial":
            return self.path
        return f"{self.scheme}:{self.host}:{self.port}"

    def __str__(self) -> str:
        if self.scheme == "serial":
            return f"serial:{self.path}?baud={self.baud}"
        return self.device


def _refuse(field: str, value, allowed: str, why: str):
    raise RangeError(field, value, allowed, f"{field} = {value!r} {why}; allowed: {allowed}")


def _host_port(spec: str, rest: str, scheme: str) -> MavlinkUrl:
    host, sep, port_s = rest.rpartition(":")
    if not sep or not host:
        _refuse("link", spec, MAVLINK_FORMS, f"needs HOST:PORT after {scheme}:")
    try:
        port = int(port_s)
    except ValueError:
        port = -1
    if not 1 <= port <= 65535:
        _refuse("link.port", port_s, "1-65535", "is not a UDP/TCP port")
    if host != "localhost":
        try:
            ipaddress.ip_address(host)
        except ValueError:
            if not all(part and (part.isalnum() or "-" in part) for part in host.split(".")):
                _refuse("link.host", host, "an IPv4 address or a host name", "is not a host")
    return MavlinkUrl(scheme, host=host, port=port)


def parse_mavlink_url(spec: str) -> MavlinkUrl:
    """``mavlink:udpin:0.0.0.0:14550`` and the other forms of :data:`MAVLINK_FORMS`."""
    head, sep, rest = spec.partition(":")
    if head != "mavlink" or not sep:
        _refuse("link", spec, MAVLINK_FORMS, "is not a MAVLink link")
    scheme, sep, rest = rest.partition(":")
    if scheme not in SCHEMES or not sep:
        _refuse("link", spec, MAVLINK_FORMS, f"uses an unknown MAVLink connection {scheme!r}")
    if scheme != "serial":
        return _host_port(spec, rest, scheme)
    path, _, query = rest.partition("?")
    if not path:
        _refuse("link", spec, MAVLINK_FORMS, "names no serial port, e.g. mavlink:serial:/dev/ttyACM0")
    baud = DEFAULT_BAUD
    for item in filter(None, query.split("&")):
        key, eq, value = item.partition("=")
        if key != "baud" or not eq:
            _refuse(f"link.{key}", value, "baud=N", "is not a known option")
        baud = int(value) if value.isdigit() else -1
        if baud not in MAVLINK_BAUDS:
            _refuse("baud", value, ", ".join(map(str, MAVLINK_BAUDS)), "is not an allowed baud")
    return MavlinkUrl("serial", path=path, baud=baud)
