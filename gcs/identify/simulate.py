"""Identification dives flown on the simulator, for the tests and the benchmark.

The whole station flies (:class:`gcs.server.station.Station` in this process on a stepped clock: the
commands, the loop, the failsafes, the recorder and its dive file), while the simulator's plant
may differ from the vehicle file the station believes in: that is how a perturbed vehicle is
identified and how its identified model is then flown.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

from gcs.flight import commands as cmd
from gcs.link.sim_link import SimLink
from gcs.shared.clock import SteppedClock
from sim.vehicle import Vehicle


def perturbed(vehicle: Vehicle, *, heave_damping=1.0, yaw_added_inertia=1.0, extra_buoyancy_n=0.0,
              thruster_lag_s: float | None = None) -> Vehicle:
    """A plant changed from its vehicle file by known amounts (the identification tests)."""
    lin = list(vehicle.linear_damping)
    lin[2] *= heave_damping
    added = list(vehicle.added_mass)
    added[5] *= yaw_added_inertia
    thrusters = vehicle.thrusters
    if thruster_lag_s is not None:
        from dataclasses import replace

        thrusters = tuple(replace(t, time_constant_s=thruster_lag_s) for t in thrusters)
    return vehicle.with_changes(linear_damping=tuple(lin), added_mass=tuple(added), thrusters=thrusters,
                                net_buoyancy_n=vehicle.net_buoyancy_n + extra_buoyancy_n)


def fly_identification(folder: Path, nominal: Vehicle, plant: Vehicle, *, duration_s: float = 300.0,
                       depth_m: float = 0.6, depth_amplitude_m: float = 0.25, yaw_amplitude_deg: float = 40.0,
                       axes=("heave", "yaw"), seed: int = 0, noise_seed: int = 1, rate_hz: float = 20.0,
                       settle_s: float = 5.0, noise: bool = True) -> Path:
    """Arm at ``depth_m``, hold, fly the manoeuvre, disarm; returns the dive file."""
    from gcs.server.station import Station

    clock = SteppedClock()
    period = 1.0 / rate_hz
    link = SimLink(plant, period, seed=noise_seed, initial_depth_m=depth_m, noise=noise)
    st = Station(nominal, clock=clock, link=link, recordings=folder, rate_hz=rate_hz)
    flight = st.flight
    replies = []

    def run(seconds: float) -> None:
        for _ in range(int(round(seconds / period))):
            clock.advance(period)
            flight.loop.tick()

    flight.submit(cmd.PilotPresence(connected=True), "station")
    run(1.0)
    flight.submit(cmd.Arm(), "api", replies.append)
    flight.submit(cmd.SetModes(auto_depth=True, auto_heading=True), "api", replies.append)
    run(settle_s)
    flight.submit(cmd.StartIdentification(axes=tuple(axes), depth_m=depth_m, yaw_deg=0.0,
                                          depth_amplitude_m=depth_amplitude_m,
                                          yaw_amplitude_deg=yaw_amplitude_deg, duration_s=duration_s,
                                          seed=seed), "api", replies.append)
    run(duration_s + 1.0)
    flight.submit(cmd.Disarm(), "api", replies.append)
    run(0.5)
    refused = [r for r in replies if r[0] != "ok"]
    if refused:
        raise RuntimeError(f"the identification flight was refused: {refused}")
    asyncio.run(st.stop())
    return max(Path(folder).glob("*.mcap"), key=lambda p: p.stat().st_mtime)
