"""The Foxglove layout of a dive (``docs/foxglove/dive-layout.json``): the dashboard's view in
Foxglove, built with the SDK's layout types so that it names only topics and fields the station
has.

Three columns: the 3D scene (world frame, following the vehicle) over the event log; depth and
its reference, heading and its reference, and the errors; the heave and yaw efforts, the six
thrusters and saturation, and the parameters (live). Plots read telemetry fields by their names
in :data:`gcs.shared.telemetry.FIELDS`; ``python -m gcs.scene.foxglove_layout`` prints the file.
"""

from __future__ import annotations

import json

from foxglove import layouts as fl

from gcs.recording import schemas
from gcs.scene import foxglove as scene
from gcs.shared.telemetry import FIELDS

TEL = schemas.TELEMETRY
#: Each plot: its title and the telemetry fields it draws (a thruster index in brackets).
PLOTS: dict[str, tuple[str, ...]] = {
    "Depth and its reference [m]": ("depth_m", "depth_ref_m"),
    "Heading and its reference [deg]": ("yaw_deg", "yaw_ref_deg"),
    "Errors [m, deg]": ("depth_err_m", "yaw_err_deg"),
    "Heave force and yaw moment [N, N·m]": ("tau_heave_n", "tau_yaw_nm"),
    "Thrusters [N]": tuple(f"thrust_n[{i}]" for i in range(6)),
    "Saturated, auto depth, auto heading": ("saturated", "auto_depth", "auto_heading"),
}


def _plot(title: str, fields: tuple[str, ...]) -> fl.PlotPanel:
    series = [fl.PlotSeries(value=f"{TEL}.{f}", enabled=True, label=f, timestamp_method="receiveTime")
              for f in fields]
    return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series, show_legend=True, legend_display="top",
                                                          is_synced=True, x_axis_val="timestamp"))


def plotted_fields() -> list[str]:
    """Every telemetry field a plot reads, without its index."""
    return sorted({f.split("[")[0] for fields in PLOTS.values() for f in fields})


def dive_layout() -> fl.Layout:
    for f in plotted_fields():
        if f not in FIELDS:
            raise ValueError(f"the layout plots {f}, which is no telemetry field")
    plots = [fl.SplitItem(content=_plot(t, f)) for t, f in PLOTS.items()]
    three_d = fl.ThreeDeePanel(title="Vehicle", config=fl.ThreeDeeConfig(
        follow_tf=scene.VEHICLE, follow_mode="follow-position", fixed_frame=scene.WORLD))
    log = fl.LogPanel(title="Events", config=fl.LogConfig(topic_to_render=scene.LOG_TOPIC, show_name=True))
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.2, content=fl.SplitContainer(direction="column", items=[
            fl.SplitItem(proportion=2, content=three_d), fl.SplitItem(content=log)])),
        fl.SplitItem(content=fl.SplitContainer(direction="column", items=plots[:3])),
        fl.SplitItem(content=fl.SplitContainer(direction="column", items=[
            *plots[3:], fl.SplitItem(content=fl.ParametersPanel(title="Parameters (live)"))])),
    ]))


def layout_json() -> str:
    """The layout file's text, keys sorted (a stable file)."""
    return json.dumps(json.loads(dive_layout().to_json()), indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":
    print(layout_json(), end="")
