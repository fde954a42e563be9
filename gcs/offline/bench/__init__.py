"""`gcs bench`: the speed figures, printed as numbers and never asserted in tests.

Benchmarks are not on the flight path, so they live here rather than beside the station's
modules. One entry point, :func:`main`, serves the CLI; each benchmark is its own module,
imported only when asked for:

* ``sim`` (:mod:`gcs.offline.bench.sim`): simulator steps per second and the paper's reproduction time;
* ``loop`` (:mod:`gcs.offline.bench.loop`): the live station loop's jitter and telemetry latency;
* ``recording`` (:mod:`gcs.offline.bench.recording`): what dive recording costs, and open/seek times;
* ``tune`` (:mod:`gcs.offline.bench.tune`): closed-loop batch throughput and the time of a tuning run.
* ``mavlink`` (:mod:`gcs.offline.bench.mavlink`): ATTITUDE-in to MANUAL_CONTROL-out latency against the
  virtual ArduSub over loopback UDP.
* ``mission`` (:mod:`gcs.offline.bench.mission`): the loop's jitter with and without a mission flying.

:mod:`gcs.offline.bench.launch` starts a real station on free ports, for the loop benchmark and the tests.
"""

from __future__ import annotations

import sys

BENCHMARKS = ("sim", "loop", "recording", "tune", "mavlink", "mission", "identify")


def main(args) -> int:
    """Run the benchmark named by ``args.what`` (one of :data:`BENCHMARKS`)."""
    if args.what == "sim":
        from gcs.offline.bench.sim import main as run
    elif args.what == "loop":
        from gcs.offline.bench.loop import main as run
    elif args.what == "recording":
        from gcs.offline.bench.recording import main as run
    elif args.what == "tune":
        from gcs.offline.bench.tune import main as run
    elif args.what == "mavlink":
        from gcs.offline.bench.mavlink import main as run
    elif args.what == "mission":
        from gcs.offline.bench.mission import main as run
    elif args.what == "identify":  # gcs/identify/bench.py: identification end to end
        from gcs.identify.bench import main as run
    else:
        print(f"gcs bench: unknown benchmark {args.what!r} (choose from {', '.join(BENCHMARKS)})", file=sys.stderr)
        return 2
    return run(args)
