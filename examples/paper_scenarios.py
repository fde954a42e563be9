"""The paper's two experiments flown from a script with the asyncio client.

    GCS_URL=http://127.0.0.1:8000 GCS_TOKEN=... python examples/paper_scenarios.py

The same flight as examples/paper_scenarios.yaml, driven from here instead of by the station:
settle at the start, fly the reference of `gcs reproduce` (from the station's schema) while
streaming telemetry, then again with the paper's floats and plastic sheet (scenario 2). Prints
the RMSE of each from the samples streamed. Start the station with `gcs run --initial-depth 0.2`.
"""

import asyncio
import math
import sys

from gcs.client import AsyncStation

DURATION_S = 30.0
SCENARIOS = {"scenario 1": {"buoyancy_n": 0.0},
             "scenario 2": {"buoyancy_n": 7.7, "damping_scale": {"yaw": 1.9}}}


async def fly(st: AsyncStation, reference: dict) -> tuple[float, float, int]:
    await st.set_trajectory(depth_m=[[5.0, reference["depth_m"][0][1]]],
                            yaw_deg=[[5.0, reference["yaw_deg"][0][1]]])
    # at rest on the reference first, as the reproduction starts (the vehicle rose while disarmed)
    await st.wait_settled(depth_tol=0.04, yaw_tol=0.5, for_s=15.0, timeout=180)
    ez, ey = [], []
    stream = st.telemetry()
    t0 = (await anext(stream)).t  # streaming before the move starts, so no sample is missed
    await st.set_trajectory(depth_m=reference["depth_m"], yaw_deg=reference["yaw_deg"])
    async for s in stream:
        if s.t > t0 + DURATION_S:
            break
        ez.append(s.depth_err_m)
        ey.append(s.yaw_err_deg)
    await stream.aclose()
    return (math.sqrt(sum(e * e for e in ez) / len(ez)), math.sqrt(sum(e * e for e in ey) / len(ey)), len(ez))


async def main() -> int:
    async with AsyncStation(name="paper_scenarios") as st:
        reference = (await st.schema())["trajectory"]["paper_reference"]
        await st.apply_preset("paper-case2")
        await st.arm()
        await st.set_modes(auto_depth=True, auto_heading=True)
        try:
            for name, env in SCENARIOS.items():
                await st.set_disturbance(**env)
                rz, ry, n = await fly(st, reference)
                print(f"{name}: rmse_z_m {rz:.5f} rmse_yaw_deg {ry:.4f} ({n} samples)")
        finally:
            await st.set_disturbance()
            await st.disarm()
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(main()))
