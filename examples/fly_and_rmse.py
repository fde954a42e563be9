"""Fly the paper's scenario 1 reference, download the dive's CSV and print its RMSE.

    GCS_URL=http://127.0.0.1:8000 GCS_TOKEN=... python examples/fly_and_rmse.py

Nothing but the station's client and the standard library: the reference comes from the
station's schema (the moves of `gcs reproduce`), the errors from the dive's CSV as recorded.
Start the station with `gcs run --initial-depth 0.2` to begin where the paper does.
"""

import csv
import io
import math
import sys
import time

from gcs.client import Station

DURATION_S = 30.0


def rmse(values):
    return math.sqrt(sum(v * v for v in values) / len(values))


def main() -> int:
    with Station(name="fly_and_rmse") as st:
        reference = st.schema()["trajectory"]["paper_reference"]
        st.apply_preset("paper-case2")
        st.arm()
        st.set_modes(auto_depth=True, auto_heading=True)
        st.set_setpoint(depth_m=reference["depth_m"][0][1], yaw_deg=reference["yaw_deg"][0][1])
        st.wait_settled(depth_tol=0.005, yaw_tol=0.5, for_s=3.0, timeout=120)
        # the window starts at the tick the trajectory started on, whenever the command got there
        started = st.set_trajectory(depth_m=reference["depth_m"], yaw_deg=reference["yaw_deg"])["started_t"]
        t0 = min(started.values())
        st.wait_until(lambda s: s.t >= t0 + DURATION_S + 0.1, timeout=300)
        dive = st.status()["recording"]["active"]
        st.disarm()  # the dive ends here and its file is completed
        for _ in range(100):  # the recorder closes the file on its own thread
            if st.recording(dive)["complete"]:
                break
            time.sleep(0.1)
        text = st.recording_csv(dive)
    rows = list(csv.reader(io.StringIO(text)))
    col = {name.split(" [")[0]: i for i, name in enumerate(rows[0])}
    window = [r for r in rows[1:] if t0 - 1e-6 <= float(r[col["t"]]) <= t0 + DURATION_S + 1e-6]
    rmse_z = rmse([float(r[col["depth_err_m"]]) for r in window])
    rmse_yaw = rmse([float(r[col["yaw_err_deg"]]) for r in window])
    print(f"dive {dive}: {len(window)} samples over {DURATION_S:g} s")
    print(f"rmse_z_m {rmse_z:.5f}")
    print(f"rmse_yaw_deg {rmse_yaw:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
