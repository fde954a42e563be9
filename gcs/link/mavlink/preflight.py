"""What the station checks on an ArduSub vehicle before it asks it to arm.

The station relies on the vehicle's own failsafes for what it cannot do once the link is gone
(docs/mavlink.md, "Failsafes"), and on the vehicle taking its inputs as the GCS's. Each check
names the parameter, its value and what is required, so the pilot knows what to set (with
QGroundControl or the station's own parameter write). ``accept_vehicle_failsafes`` on the arm
request skips the failsafe checks (a bench test with the vehicle on a stand), never the GCS id.
"""

from __future__ import annotations

from collections.abc import Callable

#: the vehicle's GCS system id, by firmware generation (SYSID_MYGCS up to 4.6, MAV_GCS_SYSID after)
GCS_SYSID_PARAMS = ("SYSID_MYGCS", "MAV_GCS_SYSID", "MAV_GCS_SYSID_HI")

#: parameter -> (a check of its value, the allowed values in words, why)
REQUIRED: dict[str, tuple[Callable[[float], bool], str, str]] = {
    "FS_GCS_ENABLE": (lambda v: v in (2.0, 4.0), "2 (disarm) or 4 (surface)",
                      "if the station dies or the tether breaks, only the vehicle can act on the lost heartbeat"),
    "FS_PILOT_INPUT": (lambda v: v == 2.0, "2 (disarm)",
                       "the station sends MANUAL_CONTROL every tick: silence means it is gone"),
    "FS_PILOT_TIMEOUT": (lambda v: 0.5 <= v <= 3.0 + 1e-6, "0.5-3 s",
                         "how long the vehicle holds the last input after the station goes"),
}


def failsafe_problems(params: dict[str, float]) -> list[str]:
    """One sentence per failsafe parameter that is missing or not what the station requires."""
    out = []
    for name, (allowed, words, why) in REQUIRED.items():
        if name not in params:
            out.append(f"{name} is not known (parameters not read); required {words}")
        elif not allowed(params[name]):
            out.append(f"{name} = {params[name]:g}; required {words}: {why}")
    return out


def gcs_sysid(params: dict[str, float]) -> tuple[str, float, float] | None:
    """(name, low, high) of the system ids the vehicle takes for its GCS, or None if unknown."""
    if "MAV_GCS_SYSID" in params:
        lo = params["MAV_GCS_SYSID"]
        hi = params.get("MAV_GCS_SYSID_HI", 0.0)
        return "MAV_GCS_SYSID", lo, hi if hi > lo else lo
    if "SYSID_MYGCS" in params:
        return "SYSID_MYGCS", params["SYSID_MYGCS"], params["SYSID_MYGCS"]
    return None


def gcs_sysid_problem(params: dict[str, float], own_sysid: int) -> str | None:
    """Why the vehicle would ignore the station's MANUAL_CONTROL (another GCS id), or None."""
    g = gcs_sysid(params)
    if g is None:
        return "the vehicle's GCS system id (SYSID_MYGCS or MAV_GCS_SYSID) is not known: parameters not read"
    name, lo, hi = g
    if not lo <= own_sysid <= hi:
        have = f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"
        return (f"{name} = {have} but the station is system {own_sysid}: the vehicle ignores its MANUAL_CONTROL "
                f"(set {name} = {own_sysid}, or start the station with ?sysid={int(lo)})")
    return None
