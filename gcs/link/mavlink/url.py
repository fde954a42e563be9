"""``--link mavlink:URL``: the connection strings a MAVLink user already knows, checked once.

The forms are pymavlink's own (``udpin:``, ``udpout:``, ``tcp:``) plus ``serial:PATH?baud=N``,
so a BlueOS endpoint, a SITL instance or ``gcs device --mavlink`` is reached with the string
its documentation gives. Everything is validated before the station starts: a wrong value is a
:class:`sim.errors.RangeError` naming the field, the value and what is allowed (``gcs run``
prints it and exits with code 2).
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass, replace
from typing import Any, NoReturn

from sim.errors import RangeError

MAVLINK_FORMS = ("mavlink:udpin:HOST:PORT, mavlink:udpout:HOST:PORT, mavlink:tcp:HOST:PORT, "
                 "mavlink:serial:PATH[?baud=N], each with [?baro=0|1|2][&sysid=N]")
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
    #: the barometer instance that is the water sensor (0, 1 or 2: SCALED_PRESSURE, 2, 3)
    baro: int = 1
    #: the station's system id; the vehicle's GCS id (SYSID_MYGCS / MAV_GCS_SYSID) must be it
    sysid: int = 255

    @property
    def device(self) -> str:
        if self.scheme == "serial":
            return self.path
        return f"{self.scheme}:{self.host}:{self.port}"

    def __str__(self) -> str:
        opts = [f"{k}={v}" for k, v, default in (("baro", self.baro, 1), ("sysid", self.sysid, 255)) if v != default]
        if self.scheme == "serial":
            return f"serial:{self.path}?" + "&".join([f"baud={self.baud}", *opts])
        return self.device + ("?" + "&".join(opts) if opts else "")


def _refuse(field: str, value: object, allowed: str, why: str) -> NoReturn:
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
    rest, _, query = rest.partition("?")
    opts = _options(query, serial=scheme == "serial")
    if scheme != "serial":
        if "baud" in opts:
            _refuse("link.baud", opts["baud"], "baud=N only on mavlink:serial:", "is not an option of a network link")
        return replace(_host_port(spec, rest, scheme), **opts)
    if not rest:
        _refuse("link", spec, MAVLINK_FORMS, "names no serial port, e.g. mavlink:serial:/dev/ttyACM0")
    return MavlinkUrl("serial", path=rest, **opts)


#: the options after ``?``: name -> (allowed values, in words)
OPTIONS = {"baud": (MAVLINK_BAUDS, ", ".join(map(str, MAVLINK_BAUDS))), "baro": ((0, 1, 2), "0, 1 or 2"),
           "sysid": (tuple(range(1, 256)), "1-255")}


def _options(query: str, *, serial: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}  # (Any: spread into MavlinkUrl's int fields)
    for item in filter(None, query.split("&")):
        key, eq, value = item.partition("=")
        if key not in OPTIONS or not eq:
            _refuse(f"link.{key}", value, "baud=N, baro=N, sysid=N", "is not a known option")
        allowed, words = OPTIONS[key]
        n = int(value) if value.isdigit() else -1
        if n not in allowed:
            _refuse(key if key == "baud" else f"link.{key}", value, words, f"is not an allowed {key}")
        out[key] = n
    return out
