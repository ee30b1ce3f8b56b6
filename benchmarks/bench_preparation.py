"""How soon the node's fast path answers the currents it meets: the bundled record fed in time.

    python benchmarks/bench_preparation.py [--rate 10] [--minutes 12] [--model full]

The currents of ``data/sample_current`` (12.42 h at 1 Hz) go, at ``--rate`` times their
recorded pace, through what the node runs for them: its :class:`Monitor` (deadband and every
decision, ``config/table1.yaml``), its :class:`FastPathAnalyzer` answering from the table
where it can (as the node's subscription callback does) and directly otherwise (as its
worker does, here in this thread), and its table preparer: the node's own thread at the
lowest CPU priority, building the pieces of the speeds met.  No DDS, so the figure is the
preparation's, not the middleware's.  Each minute of wall time prints how many analyses
the table answered, the pieces built, and the current speed.  The buoy_parameters messages
are not applied (the table of one parameter set).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cable_buoy_ros.bags.bag_io import BagReader  # noqa: E402
from cable_buoy_ros.bags.replay import config_from_params_file  # noqa: E402
from cable_buoy_ros.monitor.fast_path import FastPathAnalyzer  # noqa: E402
from cable_buoy_ros.monitor.monitor import Monitor  # noqa: E402
from cable_buoy_ros.monitor.threads import limit_blas_threads  # noqa: E402
from cable_buoy_ros.ros import messages  # noqa: E402
from cable_buoy_ros.ros.mooring_monitor import (SWITCH_INTERVAL,  # noqa: E402
                                                _TablePreparer)

RECORD = REPO / "data" / "sample_current"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=10.0, help="times the recorded pace")
    parser.add_argument("--minutes", type=float, default=12.0, help="wall time to run")
    parser.add_argument("--model", default="full")
    args = parser.parse_args()
    config = config_from_params_file(REPO / "config" / "table1.yaml")
    config.parameters["modes.model"] = args.model
    analyzer = FastPathAnalyzer()
    monitor = Monitor(config.parameters, config.options, analyze=analyzer)
    limit_blas_threads(monitor.blas_threads)
    sys.setswitchinterval(SWITCH_INTERVAL)          # as the node's main()
    preparer = _TablePreparer(analyzer)
    print(f"{RECORD.name} at x{args.rate:g}, model {args.model}: per minute of wall time, "
          "the analyses answered by the table")
    counts = {"table": 0, "direct": 0}
    start, first_ns, report_at = time.monotonic(), None, 60.0
    try:
        with BagReader(RECORD) as reader:
            for message in reader.messages(["/current"]):
                first_ns = message.timestamp if first_ns is None else first_ns
                due = start + (message.timestamp - first_ns) / 1e9 / args.rate
                time.sleep(max(due - time.monotonic(), 0.0))
                east, north, stamp_ns = messages.current_from_cdr(message.data)
                step = monitor.on_current(east, north, stamp_ns, message.timestamp)
                if step.request is not None:
                    request = step.request
                    answer = analyzer.from_table(request.system, *request.current,
                                                 request.settings)
                    counts["table" if answer is not None else "direct"] += 1
                    monitor.settle(step, message.timestamp, answer)
                elapsed = time.monotonic() - start
                if elapsed >= report_at:
                    analysed = counts["table"] + counts["direct"]
                    print(f"{elapsed / 60:5.1f} min ({(message.timestamp - first_ns) / 3.6e12:5.2f}"
                          f" h of record): {counts['table']}/{analysed} from the table "
                          f"({100 * counts['table'] / max(analysed, 1):3.0f} %), pieces "
                          f"{analyzer.status_values()[0][1]}, speed "
                          f"{math.hypot(east, north):.2f} m/s", flush=True)
                    counts = dict.fromkeys(counts, 0)
                    report_at += 60.0
                    if elapsed >= args.minutes * 60.0:
                        break
    finally:
        preparer.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
