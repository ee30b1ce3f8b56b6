"""Bag subcommands of ``cable-buoy``: make-sample-bag, replay, replay-archive, plot, demo.

``cli.py`` calls :func:`register` with its subparsers action.  Each command's
``run(args)`` returns the exit status: 0 on success, 2 after printing one line
``cable-buoy <command>: error: <reason>`` on stderr for every failure the user
can cause (unreadable, corrupt, truncated, empty or wrong-typed bags, bad
params files, existing outputs, infeasible configurations).  Nothing is left
half-written on failure or Ctrl-C (KeyboardInterrupt propagates to the CLI,
which exits 130); SIGTERM is handled like Ctrl-C.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading

from cable_buoy_ros.bags.bag_io import STORAGE_FORMATS, BagError, check_outputs

__all__ = ["register", "EXIT_USAGE"]

EXIT_USAGE = 2


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number: {text!r}")
    return value


def _positive_integer(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1: {text!r}")
    return value


def _process_count(text: str) -> int:
    """A count of worker processes, at most four per core: each computes on one BLAS
    thread, so more only compete (99999 once spawned until the load average was 139)."""
    value = _positive_integer(text)
    limit = 4 * (os.cpu_count() or 1)
    if value > limit:
        raise argparse.ArgumentTypeError(f"must be at most {limit} (four per core of this "
                                         f"machine): {text!r}")
    return value


def _fail(command: str, error: BaseException) -> int:
    text = " ".join(str(error).split()) or type(error).__name__
    print(f"cable-buoy {command}: error: {text}", file=sys.stderr)
    return EXIT_USAGE


def _errors():
    """Exception types that are the user's problem (reported in one line, exit 2)."""
    from cable_buoy_ros.tools.demo import DemoError
    from cable_buoy_ros.monitor.params_file import ParamsFileError
    from cable_buoy_ros.physics import InfeasibleSystemError, ParameterError
    return (BagError, DemoError, ParamsFileError, ParameterError, InfeasibleSystemError,
            OSError)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _guard(command: str, func):
    def run(args) -> int:
        # SIGTERM cleans up like Ctrl-C (temporary outputs removed, child processes stopped)
        previous = None
        if threading.current_thread() is threading.main_thread():
            previous = signal.signal(signal.SIGTERM, _interrupt)
        try:
            return func(args)
        except _errors() as error:
            return _fail(command, error)
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
    return run


# --------------------------------------------------------------------- commands
def _make_sample_bag(args) -> int:
    from cable_buoy_ros.bags.sample_bag import write_sample_bag
    from cable_buoy_ros.bags.sample_record import SampleRecordConfig
    from cable_buoy_ros.physics import ParameterError

    try:
        config = SampleRecordConfig(hours=args.hours, seed=args.seed)
    except ValueError as error:     # a record no bag can hold: one line, exit 2
        raise ParameterError(str(error)) from None
    compress = None if args.compress is None else args.compress
    if compress and args.storage != "mcap":
        raise BagError("--compress needs --storage mcap")
    info = write_sample_bag(args.out, config, storage=args.storage, compress=compress,
                            overwrite=args.force)
    counts = info["counts"]
    print(f"wrote {args.out}: {counts['/current']} /current + {counts['/buoy_parameters']} "
          f"/buoy_parameters messages, {config.duration_s / 3600:.2f} h at "
          f"{config.rate_hz:g} Hz ({args.storage}{', zstd' if info['compressed'] else ''})")
    return 0


def _replay(args) -> int:
    from cable_buoy_ros.bags.replay import config_from_params_file, replay_bag

    # the configuration first: an OUT_BAG taken for a --topics name is named as unknown
    config = config_from_params_file(args.params, current_topic=args.current_topic,
                                     parameters_topic=args.parameters_topic,
                                     topics=args.topics)
    if args.table_store is not None:
        config.options["table_store"] = args.table_store
    if args.out_bag is None and args.csv is None:
        raise BagError("nothing to write: give OUT_BAG, --csv FILE or both")
    result = replay_bag(args.in_bag, args.out_bag, config, csv_path=args.csv,
                        storage=args.storage, progress=args.progress, overwrite=args.force,
                        compress=args.compress, build_workers=args.build_workers)
    for problem in result.table_store_problems:
        print(f"cable-buoy replay: warning: {problem}", file=sys.stderr)
    outcomes = ", ".join(f"{k} {v}" for k, v in sorted(result.outcomes.items()))
    written = ", ".join(str(path) for path in (args.out_bag, args.csv) if path is not None)
    print(f"replayed {result.messages_read} messages ({outcomes}) in {result.seconds:.1f} s "
          f"({result.rate:.0f} msg/s) -> {written}")
    return 0


def _replay_archive(args) -> int:
    from cable_buoy_ros.bags.archive import ArchiveError, run_archive

    if args.workers is not None and args.scheduler is not None:
        raise ArchiveError("--workers is for the local cluster; the cluster at --scheduler "
                           "has its own workers")
    result = run_archive(args.bags, args.out, params=args.params, fmt=args.format,
                         workers=args.workers, scheduler=args.scheduler,
                         progress=args.progress, table_store=args.table_store,
                         error_prefix="cable-buoy replay-archive: error: ",
                         warning_prefix="cable-buoy replay-archive: warning: ")
    skipped = len(result.rows) - len(result.replayed) - len(result.failed)
    print(f"replay-archive: {len(result.rows)} bags ({len(result.replayed)} replayed, "
          f"{skipped} up to date, {len(result.failed)} failed), {result.messages} messages "
          f"in {result.seconds:.1f} s -> {result.summary}")
    return EXIT_USAGE if result.failed else 0


def _plot(args) -> int:
    from cable_buoy_ros.tools.plotting import (format_summary, image_format, load_results,
                                               plot_results, summarize)

    check_outputs([args.source], [args.out])
    image_format(args.out)              # before the bag is read
    results = load_results(args.source)
    path = plot_results(results, args.out, title=args.title)
    if not args.quiet:
        print(format_summary(summarize(results)))
    print(f"wrote {path}")
    return 0


def _demo(args) -> int:
    from cable_buoy_ros.tools.demo import run_demo

    run_demo(bag=args.bag, params=args.params, rate=args.rate, out_dir=args.out_dir,
             plot=not args.no_plot)
    return 0


def register(subparsers) -> None:
    """Add make-sample-bag, replay, replay-archive, plot and demo to ``subparsers``."""
    p = subparsers.add_parser(
        "make-sample-bag", help="write a synthetic tidal current record as a rosbag2 bag",
        description="Synthetic 1 Hz current record (M2 tide, drift, turbulence, a veer) on "
                    "/current plus buoy_parameters changes, as a rosbag2 bag directory.")
    p.add_argument("out", help="output bag directory (must not exist unless --force)")
    p.add_argument("--hours", type=_positive, default=12.42,
                   help="record length in hours (default 12.42 = one M2 cycle)")
    p.add_argument("--storage", choices=STORAGE_FORMATS, default="sqlite3",
                   help="storage plugin (default sqlite3)")
    p.add_argument("--compress", action=argparse.BooleanOptionalAction, default=None,
                   help="zstd chunk compression (mcap only; default on for mcap)")
    p.add_argument("--seed", type=int, default=20240601, help="random seed (reproducible)")
    p.add_argument("--force", action="store_true", help="replace an existing output")
    p.set_defaults(run=_guard("make-sample-bag", _make_sample_bag))

    p = subparsers.add_parser(
        "replay", help="run a recorded bag offline through the node's computation",
        description="Feed every /current and /buoy_parameters message of IN_BAG to the "
                    "node's logic and write what the node publishes into OUT_BAG, and/or "
                    "a CSV time series (with --csv alone the node's messages are not built: "
                    "about twice as fast).")
    p.add_argument("in_bag", help="input bag (directory, .db3 or .mcap)")
    p.add_argument("out_bag", nargs="?",
                   help="output bag directory (must not exist unless --force); "
                        "may be left out with --csv")
    p.add_argument("--params", help="ROS params file of the node (default: Table 1 defaults)")
    p.add_argument("--csv", help="write a CSV time series here (must not exist unless "
                                 "--force)")
    p.add_argument("--storage", choices=STORAGE_FORMATS,
                   help="output storage (default: that of the input)")
    p.add_argument("--compress", action="store_true",
                   help="zstd chunk compression of the output (mcap only)")
    p.add_argument("--topics", nargs="+", metavar="NAME",
                   help="write only these of the node's outputs to OUT_BAG (default: all "
                        "it publishes): its topic names without the node's prefix, "
                        "in_plane_frequencies ... out_of_plane_damping_ratios, or "
                        "diagnostics; the input topics are copied, the CSV is unaffected")
    p.add_argument("--table-store", metavar="DIR",
                   help="keep the fast path's tables in DIR, one file per parameter set, and "
                        "start from those kept there (default: the params file's table_store; "
                        "none)")
    p.add_argument("--build-workers", type=_process_count, default=1, metavar="N",
                   help="processes building the fast path's tables (the same tables, "
                        "sooner on several cores; default 1: in this process)")
    p.add_argument("--current-topic", default="/current")
    p.add_argument("--parameters-topic", default="/buoy_parameters")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing output bag or CSV (never the input)")
    p.set_defaults(run=_guard("replay", _replay))

    p = subparsers.add_parser(
        "replay-archive", help="replay many bags on a Dask cluster into per-bag tables",
        description="Replay every BAG (one task per bag, as cable-buoy replay BAG --csv) on a "
                    "Dask LocalCluster of N worker processes or on the cluster at --scheduler; "
                    "one table per bag and summary.csv in --out.  Bags whose table is complete "
                    "and up to date are skipped.  Needs the archive extra "
                    "(pip install 'cable_buoy_ros[archive]').")
    p.add_argument("bags", nargs="+", metavar="BAG", help="input bags (directory, .db3, .mcap)")
    p.add_argument("--params", required=True, help="ROS params file of the node")
    p.add_argument("--out", required=True, help="output folder (tables, summary.csv)")
    p.add_argument("--workers", type=_process_count,
                   help="worker processes of the local cluster (default: the machine's cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="use the Dask cluster of this scheduler (e.g. tcp://host:8786); "
                        "its workers must see the bags and --out at the same paths")
    p.add_argument("--table-store", metavar="DIR",
                   help="keep the fast path's tables in DIR (seen by every worker), one file "
                        "per parameter set, built once for all the bags (default: the params "
                        "file's table_store; none)")
    p.add_argument("--format", choices=("csv", "parquet"), default="csv",
                   help="table format (default csv)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress line on stderr (default: when stderr is a terminal)")
    p.set_defaults(run=_guard("replay-archive", _replay_archive))

    p = subparsers.add_parser(
        "plot", help="plot current, tensions, frequencies and VIV intervals",
        description="Plot an output bag (replay or live recording) or a replay CSV.")
    p.add_argument("source", help="output bag or CSV of cable-buoy replay")
    p.add_argument("--out", required=True, help="image file (.png, .svg, .pdf)")
    p.add_argument("--title")
    p.add_argument("--quiet", action="store_true", help="do not print the summary")
    p.set_defaults(run=_guard("plot", _plot))

    p = subparsers.add_parser(
        "demo", help="live demo: node + bag player + recorder on the bundled sample",
        description="Start mooring_monitor (use_sim_time) on config/table1.yaml, play the "
                    "bundled sample record into it, record its outputs, summarise and plot.")
    p.add_argument("--rate", type=_positive, default=600.0,
                   help="playback speed factor (default 600)")
    p.add_argument("--bag", help="record to play (default: the bundled data/sample_current)")
    p.add_argument("--params", help="node params file (default: the bundled table1.yaml)")
    p.add_argument("--out-dir", default="cable_buoy_demo",
                   help="where the recorded bag, plot and logs go (default ./cable_buoy_demo)")
    p.add_argument("--no-plot", action="store_true")
    p.set_defaults(run=_guard("demo", _demo))
