"""The `gcs study` and `gcs tune` command lines (registered by :mod:`gcs.cli` in one place)."""

from __future__ import annotations

import argparse

from gcs.control.gains import PRESETS

BUILTIN = ("paper1", "paper2", "paper2-literal")  # gcs.tuning.scenario.BUILTIN, named without importing it


def _common(p: argparse.ArgumentParser, uncertainty: str, n: int) -> None:
    p.add_argument("--scenario", default="paper1",
                   help=f"{', '.join(BUILTIN)} or a scenario file (.toml/.json; docs/tuning.md)")
    p.add_argument("--uncertainty", default=uncertainty,
                   help="default (the shipped file), none (the nominal vehicle) or an uncertainty file")
    p.add_argument("-n", "--vehicles", dest="n", type=int, default=n, help=f"Monte-Carlo vehicles (default {n})")
    p.add_argument("--seed", type=int, default=1, help="draws the vehicles and their sensor noise (default 1)")
    p.add_argument("--chunk", type=int, default=256, help="runs per batch sent to a core or a worker (256)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the batches on this Dask cluster")
    p.add_argument("--vehicle", default="l2rov", help="the nominal vehicle: preset name or vehicle file (l2rov)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plots", metavar="DIR", help="write PNG figures (needs matplotlib, the 'paper' extra)")


def add_parsers(sub) -> None:
    s = sub.add_parser("study", help="Monte-Carlo robustness study of a gain set")
    s.add_argument("--gains", default="paper-case2", help=f"{', '.join(PRESETS)} or a gain file (JSON)")
    s.add_argument("--spec", help="pass criteria, e.g. depth.rmse=0.01,yaw.ss_err=0.05 (each metric <= bound)")
    _common(s, "default", 100)

    t = sub.add_parser("tune", help="find gains minimising ISTSE (Optuna), optionally robust or two-objective")
    t.add_argument("--axes", default="depth", help="depth, yaw or depth,yaw")
    t.add_argument("--law", default="case2", choices=["case1", "case2"],
                   help="case1: linear PD+ (k_p, k_d); case2: NLPD+ (b, d, mu of P and D)")
    t.add_argument("--trials", type=int, default=200, help="candidates evaluated (200)")
    t.add_argument("--batch", type=int, default=20, help="candidates per batch: the CMA-ES population (20)")
    t.add_argument("--sampler", default="cmaes", choices=["cmaes", "tpe"], help="one objective (two: NSGA-II)")
    t.add_argument("--objectives", default="istse", choices=["istse", "istse,int"],
                   help="istse, or istse,int for the Pareto front against the paper's INT")
    t.add_argument("--robust", default="mean", choices=["mean", "quantile"], help="aggregate over the vehicles")
    t.add_argument("--quantile", type=float, default=0.9, help="with --robust quantile (0.9)")
    t.add_argument("--sat-budget", type=float, metavar="S", help="at most S seconds saturated per tuned axis")
    t.add_argument("--range", action="append", metavar="AXIS.GAIN=LO:HI", help="narrow a gain's search range")
    t.add_argument("--base", help="gain set for what is not tuned (default: the law's paper preset)")
    t.add_argument("--out", metavar="FILE", help="write the best gains as a gain file (gcs run --gains FILE)")
    _common(t, "none", 1)


def main(args) -> int:
    if args.command == "study":
        from gcs.tuning import study

        return run_command(args, "study", study.spec_from_args, study.run_study, study.format_study)
    from gcs.tuning import tune

    return run_command(args, "tune", tune.spec_from_args, tune.run_tune, tune.format_tune,
                       tune.write_gains_to(args.out), ok=lambda result: result["best"] is not None)


def run_command(args, kind: str, build, run, fmt, after=None, ok=None) -> int:
    """The common shape of `gcs study` and `gcs tune`: the spec from the options (exit 2 naming
    the field, value and range), the figure writer checked before any run, then the run, its
    figures, and JSON or the table. Exit 1 when ``ok(result)`` says the run found nothing."""
    import json
    import sys

    from gcs.offline.paper.tuning_plots import figure_writer_or_none

    try:
        spec = build(args)
    except ValueError as exc:
        print(f"gcs {kind}: {exc}", file=sys.stderr)
        return 2
    plots = None
    if args.plots:
        plots = figure_writer_or_none(kind)
        if plots is None:
            return 2
    result = run(spec)
    notes = after(result) if after is not None else []
    if plots is not None:
        plots(result, args.plots)
        notes.append(f"figures written to {args.plots}")
    print(json.dumps(result) if args.json else "\n".join([fmt(result), *notes]))
    return 0 if ok is None or ok(result) else 1
