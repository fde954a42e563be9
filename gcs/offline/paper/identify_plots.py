"""Figures of an identification (gcs identify --plots; matplotlib, the ``paper`` extra): per axis,
the measured body speed against the speed predicted on held-out data, and the equation residual."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

UNITS = {"heave": ("heave speed w (m/s)", "residual force (N)"),
         "yaw": ("yaw rate r (rad/s)", "residual moment (N m)")}


def write_plots(report: dict, folder: str | Path) -> list[Path]:
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for axis, a in report["axes"].items():
        speed_label, res_label = UNITS[axis]
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6.5), constrained_layout=True)
        p = a["prediction"]
        ax1.plot(p["t"], p["measured"], ".", ms=2, label="measured")
        ax1.plot(p["t"], p["predicted"], ".", ms=2, label="predicted (model fitted without this block)")
        ax1.set_ylabel(speed_label)
        ax1.set_title(f"{axis}: held-out prediction, NRMSE {a['nrmse_heldout']:.3f}")
        ax1.legend(loc="upper right", markerscale=4)
        r = a["residual"]
        ax2.plot(r["t"], r["residual"], lw=0.6)
        ax2.set_xlabel("t (s)")
        ax2.set_ylabel(res_label)
        ax2.set_title("equation residual of the fit")
        path = out / f"identify_{axis}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
