"""``gcs identify``: a dive in, the identified parameters out, in words, JSON, plots and a
vehicle overlay.

:func:`identify` runs the estimator (:mod:`gcs.identify.estimate`) on each axis the dive can
give and adds what a reader needs to trust the numbers: the vehicle file's values beside them,
a verdict per parameter on how well the manoeuvre excited it (from its interval), one per axis
on how well the data told the parameters apart (the condition number of the scaled sensitivity
matrix) and how well the model predicts data it was not fitted on (held-out normalised RMSE).
"""

from __future__ import annotations

import datetime as dt
import json
import math
import sys
from pathlib import Path

from gcs.identify import estimate
from gcs.identify.data import IdentificationError, load
from sim.overlay import FORMAT, PARAMETERS, dump_overlay, nominal_values
from sim.vehicle import load_vehicle

AXES = ("heave", "yaw")
#: relative 95 % half-width below which a parameter is "well determined", and "usable"
WELL, USABLE = 0.05, 0.20
COND_GOOD, COND_FAIR = 30.0, 300.0


def parameter_verdict(name: str, value: float, ci: tuple[float, float], dropped: dict | None) -> tuple[str, bool]:
    """(words, trusted) for one estimate."""
    if dropped is not None:
        return (f"not distinguishable from zero (estimate {dropped['value']:.3g}, interval "
                f"[{dropped['ci95'][0]:.3g}, {dropped['ci95'][1]:.3g}]): 0 is used; "
                + estimate.HINTS[name] + " to see it"), True
    half = (ci[1] - ci[0]) / 2.0
    rel = half / abs(value) if value else math.inf
    if rel <= WELL:
        return f"well determined (+-{100 * rel:.1f} %)", True
    if rel <= USABLE:
        return f"usable (+-{100 * rel:.0f} %)", True
    return f"poorly excited (+-{100 * rel:.0f} %): {estimate.HINTS[name]}", False


def axis_verdict(cond: float, nrmse: float) -> str:
    if cond <= COND_GOOD:
        sep = "the manoeuvre told the parameters apart"
    elif cond <= COND_FAIR:
        sep = "some parameters are partly confounded"
    else:
        sep = "some parameters cannot be told apart: fly the identification manoeuvre"
    fit = (f"the model predicts held-out data to {100 * (1 - nrmse):.0f} % (NRMSE {nrmse:.2f})"
           if math.isfinite(nrmse) else "no held-out prediction")
    return f"{sep} (condition number {cond:.0f}); {fit}"


def identify(path: str | Path, axes: tuple[str, ...] | None = None) -> dict:
    """The report of one dive. ``axes=None``: every axis the dive can give (an axis it cannot
    give is reported with its reason); named axes must all succeed (IdentificationError)."""
    d = load(path)
    meta = d.metadata.get("dive", {})
    name = meta.get("vehicle")
    try:
        vehicle = load_vehicle(name) if name else None
    except ValueError:
        vehicle = None
    nominal = nominal_values(vehicle) if vehicle is not None else {}
    coupling = None
    if vehicle is not None:
        M = vehicle.mass_matrix()
        coupling = (float(M[5, 3]), float(M[5, 4]))
    out = {"file": str(d.path), "vehicle": name, "duration_s": float(d["t"][-1] - d["t"][0]),
           "rate_hz": 1.0 / d.period_s, "manoeuvres": d.manoeuvres, "axes": {}, "errors": {}}
    for axis in axes or AXES:
        try:
            r = estimate.identify_axis(d, axis, coupling=coupling)
        except IdentificationError as exc:
            if axes:
                raise
            out["errors"][axis] = str(exc)
            continue
        params = {}
        for p in r.names:
            unit, symbol = PARAMETERS[(axis, p)]
            words, trusted = parameter_verdict(p, r.values[p], r.ci95[p], r.dropped.get(p))
            params[p] = {"value": r.values[p], "ci95": list(r.ci95[p]), "unit": unit, "symbol": symbol,
                         "nominal": nominal.get((axis, p)), "verdict": words, "trusted": trusted}
        out["axes"][axis] = {
            "parameters": params, "samples": r.samples, "usable_s": r.usable_s,
            "saturated_fraction": r.saturated_fraction, "condition_number": r.condition_number,
            "nrmse_heldout": r.nrmse, "verdict": axis_verdict(r.condition_number, r.nrmse),
            "prediction": r.prediction, "residual": r.residual}
    if not out["axes"]:
        raise IdentificationError("; ".join(out["errors"].values()))
    out["overlay"] = overlay_of(out)
    return out


def overlay_of(report: dict) -> dict:
    """The vehicle overlay of a report: every identified parameter, value, interval, source."""
    src = Path(report["file"]).name
    ov = {"overlay": {"format": FORMAT, "base": report["vehicle"] or "", "source": src,
                      "created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds").replace("+00:00", "Z"),
                      "method": "gcs identify: modulating-function least squares, jackknife 95 % intervals"}}
    for axis, a in report["axes"].items():
        ov[axis] = {p: {"value": e["value"], "ci95": e["ci95"], "unit": e["unit"],
                        "source": f"identified from {src}" + ("" if e["trusted"] else " (poorly excited)")}
                    for p, e in a["parameters"].items()}
    return ov


def format_report(r: dict) -> str:
    lines = [f"{Path(r['file']).name}: {r['vehicle'] or 'unknown vehicle'}, {r['duration_s']:.0f} s at "
             f"{r['rate_hz']:.0f} Hz, {len(r['manoeuvres'])} identification manoeuvre(s)"]
    for axis, a in r["axes"].items():
        lines.append("")
        lines.append(f"{axis}: {a['usable_s']:.0f} s used, thrusters saturated {100 * a['saturated_fraction']:.0f} % "
                     f"of it")
        lines.append(f"  {'parameter':<26}{'estimate':>12}{'95 % interval':>26}{'vehicle file':>14}  verdict")
        for p, e in a["parameters"].items():
            label = f"{p.replace('_', ' ')} ({e['symbol']})"
            nom = "" if e["nominal"] is None else f"{e['nominal']:.4g}"
            ci = f"[{e['ci95'][0]:.4g}, {e['ci95'][1]:.4g}]"
            lines.append(f"  {label:<26}{e['value']:>12.4g}{ci:>26}{nom:>14}  {e['unit']}; {e['verdict']}")
        lines.append(f"  {a['verdict']}")
    for axis, why in r["errors"].items():
        lines.append("")
        lines.append(f"{axis}: not identified: {why}")
    return "\n".join(lines)


def _plot_writer():
    try:
        from gcs.offline.paper.identify_plots import write_plots
    except ModuleNotFoundError as e:
        if e.name is None or e.name.split(".")[0] != "matplotlib":
            raise
        return None
    return write_plots


def main(args) -> int:
    from gcs.offline.paper import PLOTS_EXTRA

    axes = None
    if args.axes:
        axes = tuple(a.strip() for a in args.axes.split(",") if a.strip())
        bad = [a for a in axes if a not in AXES]
        if bad or not axes:
            print(f"gcs identify: axes = {args.axes!r}: choose from {', '.join(AXES)}", file=sys.stderr)
            return 2
    write_plots = None
    if args.plots:
        write_plots = _plot_writer()
        if write_plots is None:
            print(f"gcs identify --plots needs matplotlib, which is not installed: {PLOTS_EXTRA}", file=sys.stderr)
            return 2
    path = Path(args.dive)
    if not path.suffix and not path.exists():  # a dive id from the dive log
        from gcs.recording.library import default_folder

        path = Path(args.recordings or default_folder()) / f"{args.dive}.mcap"
    try:
        r = identify(path, axes)
    except IdentificationError as exc:
        print(f"gcs identify: {exc}", file=sys.stderr)
        return 1
    if args.out:
        Path(args.out).write_text(dump_overlay(r["overlay"], header=(
            f"Vehicle overlay identified by gcs identify from {Path(r['file']).name}.\n"
            f"Fly it with: gcs run --vehicle {r['vehicle']} --model {Path(args.out).name}")))
    if write_plots is not None:
        write_plots(r, args.plots)
    if args.json:
        print(json.dumps(r))
    else:
        print(format_report(r))
        if args.out:
            print(f"\nvehicle overlay written to {args.out}")
        if args.plots:
            print(f"plots written to {args.plots}")
    return 0
