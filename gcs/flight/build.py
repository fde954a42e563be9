"""The flight of a configuration's flight part (gcs.server.config.StationConfig.flight_part):
the vehicle link opened and the :class:`~gcs.flight.flight.Flight` built, the same in either
process (the control process, or the server with ``--single-process``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from gcs.flight.failsafe.config import FailsafeConfig

if TYPE_CHECKING:
    from gcs.flight.flight import Flight
    from gcs.link import VehicleLink
    from gcs.shared.clock import Clock
    from sim.vehicle import Vehicle


def open_link(spec: str, vehicle: Vehicle, *, rate_hz: float, seed: int, initial_depth_m: float) -> VehicleLink:
    """The vehicle link of a ``--link`` value, open (SerialLinkError if it cannot be)."""
    from gcs.link.serial_link import parse_link_spec

    parsed = parse_link_spec(spec)
    if parsed.kind == "mavlink":
        from gcs.link.mavlink.link import MavlinkLink

        assert parsed.mavlink is not None  # parse_link_spec gives a "mavlink" spec its URL
        mavlink = MavlinkLink(parsed.mavlink, vehicle, rate_hz=rate_hz)
        mavlink.open()
        return mavlink
    if parsed.kind == "serial":
        from gcs.link.serial_link import SerialLink

        assert parsed.path is not None  # and a "serial" one its port
        serial = SerialLink(parsed.path, baud=parsed.baud,
                            rho_g=vehicle.water_density_kgm3 * vehicle.gravity_mps2,
                            sensor_rate_hz=vehicle.sensors.rate_hz)
        serial.open()
        return serial
    from gcs.link.sim_link import SimLink

    return SimLink(vehicle, 1.0 / rate_hz, seed=seed, initial_depth_m=initial_depth_m)


def build_flight(part: dict[str, Any], clock: Clock, out: Callable[[str, object], None] | None, *,
                 link: VehicleLink | None = None, vehicle: Vehicle | None = None) -> Flight:
    """The flight of ``StationConfig.flight_part()``: the same in either process."""
    from gcs.flight.flight import Flight
    from sim.vehicle import load_vehicle

    vehicle = vehicle or load_vehicle(part["vehicle"])
    if part["link"].startswith("mavlink:"):
        # the station asks a MAVLink vehicle for its samples at the control rate
        vehicle = vehicle.with_changes(sensors=dataclasses.replace(vehicle.sensors, rate_hz=part["rate_hz"]))
    failsafe = FailsafeConfig(**part["failsafe"])
    if link is None:
        link = open_link(part["link"], vehicle, rate_hz=part["rate_hz"], seed=part["seed"],
                         initial_depth_m=part["initial_depth_m"])
    try:
        extra: dict[str, Any] = {}
        if part.get("gains") is not None:
            from gcs.control.gains import load_gains

            extra["gains"] = load_gains(part["gains"])
        flight = Flight(vehicle, link, clock, rate_hz=part["rate_hz"], time_scale=part["time_scale"],
                        failsafe=failsafe, out=out, **extra)
        if part.get("model") is not None:
            from gcs.identify.command import set_model

            set_model(flight, part["model"])
        return flight
    except Exception:
        link.close()
        raise
