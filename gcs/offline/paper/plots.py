"""PNG figures of `gcs reproduce --plots DIR`, in the manner of the paper's Figures 5 and 10-13.

Each of Figures 10-13 is one scenario and case: reference and actual, error, and control input,
for depth (left) and yaw (right). Figure 5 is the saturation term u(h) for several mu.

This is the only module that imports matplotlib (the optional ``paper`` extra), at import time,
so that importing it is the test of whether figures can be drawn.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window: also on machines without a display

import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402

FIGURES = {
    ("scenario1", "case1"): "fig10_scenario1_case1.png",
    ("scenario1", "case2"): "fig11_scenario1_case2.png",
    ("scenario2", "case1"): "fig12_scenario2_case1.png",
    ("scenario2", "case2"): "fig13_scenario2_case2.png",
    ("scenario2_literal", "case1"): "fig12b_scenario2_literal_case1.png",
    ("scenario2_literal", "case2"): "fig13b_scenario2_literal_case2.png",
}


def figure_tracking(run, title: str, path: Path) -> None:
    fig, ax = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    ax[0, 0].plot(run.t, run.z_ref, "--", label="reference")
    ax[0, 0].plot(run.t, run.z, label="actual")
    ax[0, 0].invert_yaxis()
    ax[0, 0].set_ylabel("depth z (m)")
    ax[0, 0].legend(loc="best")
    ax[1, 0].plot(run.t, run.e_z)
    ax[1, 0].set_ylabel("error e_z (m)")
    ax[2, 0].plot(run.t, run.tau_z)
    ax[2, 0].set_ylabel("tau_z (N)")
    ax[0, 1].plot(run.t, run.yaw_ref_deg, "--", label="reference")
    ax[0, 1].plot(run.t, run.yaw_deg, label="actual")
    ax[0, 1].set_ylabel("yaw (deg)")
    ax[0, 1].legend(loc="best")
    ax[1, 1].plot(run.t, run.e_yaw_deg)
    ax[1, 1].set_ylabel("error e_yaw (deg)")
    ax[2, 1].plot(run.t, run.tau_yaw)
    ax[2, 1].set_ylabel("tau_yaw (N m)")
    for a in ax[2]:
        a.set_xlabel("time (s)")
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def figure_saturation(path: Path) -> None:
    from gcs.control.saturation import nl_term

    h = np.linspace(-3.0, 3.0, 601)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for mu in (0.0, 0.25, 0.5, 0.75, 1.0):
        ax.plot(h, nl_term(h, 1.0, 1.0, mu), label=f"mu = {mu}")
    ax.axvspan(-1.0, 1.0, color="grey", alpha=0.1, label="linear region |h| <= d")
    ax.set_xlabel("h")
    ax.set_ylabel("u(h; b=1, d=1, mu)")
    ax.set_title("Figure 5: saturation term for several mu")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_figures(runs: dict, directory: str | Path) -> list[Path]:
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for (scenario, case), name in FIGURES.items():
        figure_tracking(runs[scenario][case], f"{scenario}, {case}", out / name)
        written.append(out / name)
    figure_saturation(out / "fig5_saturation.png")
    written.append(out / "fig5_saturation.png")
    return written
