"""PNG figures of `gcs study --plots DIR` and `gcs tune --plots DIR` (here because only this
package may import matplotlib, the optional `paper` extra).

Study: a histogram of each criterion per axis over the Monte-Carlo vehicles, and the envelope
(5-95 % band, median, min-max) of the depth and yaw trajectories against the reference. Tune:
the convergence (best objective against evaluations) and, with two objectives, the Pareto front
of ISTSE against INT, with the paper's gains marked. matplotlib is the optional ``paper``
extra; figure_writer_or_none imports this module only when figures are asked for.
"""

from __future__ import annotations

import sys
from pathlib import Path

from gcs.offline.paper import PLOTS_EXTRA


def figure_writer_or_none(kind: str):
    """``write_study`` or ``write_tune``, or None (with a message) without matplotlib."""
    try:
        import matplotlib  # noqa: F401
    except ModuleNotFoundError:
        print(f"gcs {kind} --plots needs matplotlib, which is not installed: {PLOTS_EXTRA}", file=sys.stderr)
        return None
    return write_study if kind == "study" else write_tune


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_study(result: dict, folder) -> list[Path]:
    from gcs.tuning.evaluate import UNITS
    from gcs.tuning.spec import AXES, METRICS

    plt = _plt()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    fig, ax = plt.subplots(len(AXES), len(METRICS), figsize=(3.2 * len(METRICS), 6))
    for i, a in enumerate(AXES):
        for j, m in enumerate(METRICS):
            x = result["per_run"][f"{a}.{m}"]
            ax[i, j].hist(x, bins=min(40, max(5, len(x) // 5)))
            ax[i, j].set_xlabel(f"{a} {m} ({UNITS[m][i]})")
            bound = result["spec"]["spec"].get(f"{a}.{m}")
            if bound is not None:
                ax[i, j].axvline(bound, color="r", ls="--", label="spec")
    fig.suptitle(f"{result['spec']['gains_name']} on {result['spec']['scenario']['name']}, {result['runs']} vehicles")
    out.append(_save(plt, fig, folder / "study_histograms.png"))
    env = result.get("envelope")
    if env:
        fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
        for i, (a, unit) in enumerate((("depth", "m"), ("yaw", "deg"))):
            e = env[a]
            ax[i].fill_between(env["t"], e["min"], e["max"], color="C0", alpha=0.15, label="min-max")
            ax[i].fill_between(env["t"], e["p5"], e["p95"], color="C0", alpha=0.35, label="5-95 %")
            ax[i].plot(env["t"], e["p50"], color="C0", label="median")
            ax[i].plot(env["t"], e["ref"], "k--", label="reference")
            ax[i].set_xlabel("t (s)")
            ax[i].set_ylabel(f"{a} ({unit})")
            ax[i].legend(loc="best")
        ax[0].invert_yaxis()
        fig.suptitle(f"envelope of {env['runs']} runs")
        out.append(_save(plt, fig, folder / "study_envelope.png"))
    return out


def write_tune(result: dict, folder) -> list[Path]:
    plt = _plt()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    conv = result["convergence"]
    if conv:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        xs = [h["trial"] + 1 for h in result["history"]]
        ax.semilogy(xs, [h["objective"] for h in result["history"]], ".", alpha=0.4, label="candidates")
        ax.semilogy([c[0] for c in conv], [c[1] for c in conv], "-", label="best so far")
        for name, v in result.get("reference_objective", {}).items():
            ax.axhline(v, ls="--", color="k" if name.endswith("1") else "r", label=f"{name}")
        ax.set_xlabel("evaluations")
        ax.set_ylabel("objective")
        ax.legend(loc="best")
        out.append(_save(plt, fig, folder / "tune_convergence.png"))
    if result.get("front"):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        ax.scatter([h["values"][1] for h in result["history"]], [h["values"][0] for h in result["history"]],
                   s=6, alpha=0.3, label="candidates")
        f = sorted(result["front"], key=lambda r: r["int"])
        ax.plot([r["int"] for r in f], [r["istse"] for r in f], "o-", color="C3", label="Pareto front")
        for name, v in result.get("reference_values", {}).items():
            ax.plot([v[1]], [v[0]], "k*" if name.endswith("1") else "r*", ms=12, label=name)
        ax.set_yscale("log")
        ax.set_xlabel("INT")
        ax.set_ylabel("ISTSE")
        ax.legend(loc="best")
        out.append(_save(plt, fig, folder / "tune_front.png"))
    return out
