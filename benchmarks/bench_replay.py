"""Offline replay throughput and memory: ``cable-buoy replay`` on a 24 h, 1 Hz record.

    python benchmarks/bench_replay.py [--hours 24] [--models taut variable_tension]
                                      [--limit N] [--csv-only] [--topics NAME ...]
                                      [--still] [--kept] [--build-workers N]
                                      [--profile] [--json FILE]

For each frequency model it writes a synthetic record (make-sample-bag, mcap),
replays it into an output bag (the full node output, as the CLI does) and
reports messages/s, wall time, and the peak memory of the replay (tracemalloc
peak of Python allocations during the run, and the process's ru_maxrss
increase).  ``--csv-only`` adds a pass that writes only the CSV table
(``cable-buoy replay IN_BAG --csv FILE``: the node's messages are not built).
``--topics NAME ...`` adds a pass into an output bag of only these outputs
(``cable-buoy replay IN_BAG OUT_BAG --topics NAME ...``), e.g. all but
``cable_shape`` and ``markers``: ``--topics in_plane_frequencies
out_of_plane_frequencies equilibrium in_plane_damping_ratios
out_of_plane_damping_ratios diagnostics``.  ``--profile`` prints where the time
goes per message (cProfile, so inflated): reading, decoding, the batched
physics, the monitor's decisions and status, serializing (cdr) and writing.
``--kept`` adds two CSV-only replays with a table store of their own (``table_store``):
the first starts empty and keeps the tables it builds, the second starts from them (a
re-run, or the next bag of an archive with the same parameter sets).
``--build-workers N`` adds a CSV-only replay whose tables are built by N processes
(``cable-buoy replay --build-workers N``), next to the CSV-only one (added with it): the
same tables and CSV, the ratio of the two printed.
``--still`` adds, per model, the replay of a record as long whose currents all stay
within the deadband (one analysis in all): what a message costs the replay besides its
analysis (reading, the monitor's decisions, the diagnostics at 1 Hz, the CSV row).

Every input message is processed: currents within the node's 5 mm/s deadband
produce no output, exactly as in the node, and the counts are reported.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import pstats
import resource
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cable_buoy_ros.bags.replay import config_from_params_file, replay_bag  # noqa: E402
from cable_buoy_ros.bags.sample_bag import write_sample_bag  # noqa: E402
from cable_buoy_ros.bags.sample_record import SampleRecordConfig  # noqa: E402

GOAL_TAUT = 20_000.0  # messages/s


def _maxrss_kib() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _limited_bag(src: Path, dst: Path, limit: int) -> Path:
    """The first ``limit`` messages of ``src`` (for slow models)."""
    from cable_buoy_ros.bags.bag_io import BagReader, BagWriter
    with BagReader(src) as reader, BagWriter(dst, "mcap", compress=True) as writer:
        for topic, msgtype in reader.topics.items():
            writer.add_topic(topic, msgtype, reader.offered_qos(topic))
        for k, msg in enumerate(reader.messages(check_count=False)):
            if k >= limit:
                break
            writer.write(msg.topic, msg.timestamp, msg.data)
    return dst


def _still_bag(path: Path, hours: float) -> Path:
    """A 1 Hz record of ``hours`` whose current moves by at most 2 mm/s: every current after
    the first falls in the node's 5 mm/s deadband."""
    from cable_buoy_ros.bags.bag_io import BagWriter
    from cable_buoy_ros.bags.sample_bag import current_message
    start = 1_717_200_000 * 10**9
    with BagWriter(path, "mcap", compress=True) as writer:
        writer.add_topic("/current", "geometry_msgs/msg/TwistStamped")
        for k in range(int(hours * 3600)):
            stamp = start + k * 10**9
            writer.write("/current", stamp, current_message(stamp, 0.6 + 0.001 * (k % 3), 0.1))
    return path


def run(model: str, bag: Path, workdir: Path, profile: bool, csv_only: bool = False,
        trace: int = 0, topics: list[str] | None = None, still: Path | None = None,
        kept: bool = False, build_workers: int = 1) -> dict:
    config = config_from_params_file(REPO / "config" / "table1.yaml")
    config.parameters["modes.model"] = model
    out = {}
    passes = [("with_output_bag", workdir / f"out_{model}", None, config)]
    if csv_only or build_workers > 1:
        passes.append(("csv_only", None, workdir / f"out_{model}.csv", config))
    if build_workers > 1:
        passes.append(("csv_build_workers", None, workdir / f"out_{model}_workers.csv",
                       config))
    if kept:
        # a table store of its own, empty for the first pass: the second starts from it
        storing = dataclasses.replace(config, options={
            **config.options, "table_store": str(workdir / f"tables_{model}")})
        passes += [("csv_storing", None, workdir / f"out_{model}.csv", storing),
                   ("csv_from_kept", None, workdir / f"out_{model}.csv", storing)]
    if topics:
        passes.append(("topics_subset", workdir / f"out_{model}_subset", None,
                       dataclasses.replace(config, topics=topics)))
    for label, out_bag, csv_path, pass_config, record in [p + (bag,) for p in passes] + (
            [("still_with_output_bag", workdir / f"still_{model}", None, config, still),
             ("still_csv_only", None, workdir / f"still_{model}.csv", config, still)]
            if still else []):
        rss0 = _maxrss_kib()
        t0 = time.perf_counter()
        result = replay_bag(record, out_bag, pass_config, csv_path=csv_path, progress=False,
                            overwrite=True, build_workers=build_workers
                            if label == "csv_build_workers" else 1)
        seconds = time.perf_counter() - t0
        out[label] = {
            "messages": result.messages_read,
            "seconds": round(seconds, 3),
            "messages_per_s": round(result.messages_read / seconds, 1),
            "analyses": result.monitor_counts["analyses"],
            "deadband_skipped": result.monitor_counts["deadband_skipped"],
            "maxrss_mib": round(_maxrss_kib() / 1024, 1),
            "maxrss_increase_mib": round((_maxrss_kib() - rss0) / 1024, 1),
            "output_messages": sum(result.outputs.values()),
        }
        if out_bag is not None:
            size = sum(f.stat().st_size for f in Path(out_bag).iterdir())
            out[label]["output_bag_mib"] = round(size / 2**20, 1)
            import shutil
            shutil.rmtree(out_bag)
    if build_workers > 1:
        out["csv_build_workers"]["same_csv"] = (
            (workdir / f"out_{model}.csv").read_bytes()
            == (workdir / f"out_{model}_workers.csv").read_bytes())
    if trace:
        # Python allocations of a replay of the first ``trace`` messages (slow: tracemalloc)
        small = _limited_bag(bag, workdir / f"trace_{model}", trace)
        tracemalloc.start()
        replay_bag(small, workdir / f"trace_out_{model}", config, progress=False,
                   overwrite=True)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out["tracemalloc_peak_mib"] = {"messages": trace, "peak_mib": round(peak / 2**20, 2)}
    if profile:
        prof = cProfile.Profile()
        prof.enable()
        replay_bag(bag, workdir / f"prof_{model}", config, progress=False, overwrite=True)
        prof.disable()
        stats = pstats.Stats(prof)
        n = out["with_output_bag"]["messages"]
        picks = {  # (file suffix, function) -> cumulative time
            "read (rosbags)": ("bag_io.py", "messages"),
            "decode (cdr)": ("cdr.py", "decode_twist_stamped"),
            "physics.analyze_batch": ("physics/analysis.py", "analyze_batch"),
            "Monitor.receive_current": ("monitor.py", "receive_current"),
            "Monitor.status": ("monitor.py", "status"),
            "cdr.diagnostic_array": ("cdr.py", "diagnostic_array"),
            "cdr.analysis_outputs": ("cdr.py", "analysis_outputs"),
            "BagWriter.write_many": ("bag_io.py", "write_many"),
        }
        breakdown = {}
        for name, (suffix, func) in picks.items():
            ct = max((v[3] for (f, _, fn), v in stats.stats.items()
                      if f.endswith(suffix) and fn == func), default=0.0)
            breakdown[name] = {"ms_per_message": round(1e3 * ct / n, 3),
                               "share": round(ct / stats.total_tt, 3)}
        out["profile_ms_per_message"] = breakdown
        out["profile_total_s"] = round(stats.total_tt, 2)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=24.0)
    parser.add_argument("--models", nargs="+", default=["taut", "variable_tension"])
    parser.add_argument("--limit", type=int, default=0,
                        help="replay only the first N messages (0 = all)")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--csv-only", action="store_true",
                        help="also time a replay that writes only the CSV table")
    parser.add_argument("--topics", nargs="+", metavar="NAME",
                        help="also time a replay into an output bag of only these outputs")
    parser.add_argument("--still", action="store_true",
                        help="also time a record as long whose currents stay in the deadband")
    parser.add_argument("--kept", action="store_true",
                        help="also time two CSV-only replays with a table store (table_store): "
                             "the first keeps its tables, the second starts from them")
    parser.add_argument("--build-workers", type=int, default=1, metavar="N",
                        help="also time a CSV-only replay whose tables N processes build")
    parser.add_argument("--tracemalloc", type=int, default=0, metavar="N",
                        help="also measure Python allocation peak on the first N messages")
    parser.add_argument("--json", help="write the results here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_replay_") as tmp:
        workdir = Path(tmp)
        bag = workdir / "record"
        t0 = time.perf_counter()
        info = write_sample_bag(bag, SampleRecordConfig(hours=args.hours), storage="mcap")
        generation = time.perf_counter() - t0
        if args.limit:
            bag = _limited_bag(bag, workdir / "record_limited", args.limit)
        still = _still_bag(workdir / "still", args.hours) if args.still else None
        results = {"hours": args.hours, "limit": args.limit or None,
                   "record_messages": sum(info["counts"].values()),
                   "generation_s": round(generation, 2), "models": {}}
        print(f"record: {args.hours:g} h at 1 Hz, {results['record_messages']} messages, "
              f"generated in {generation:.1f} s" + (f"; replaying the first {args.limit}"
                                                    if args.limit else ""))
        for model in args.models:
            r = run(model, bag, workdir, args.profile, args.csv_only, args.tracemalloc,
                    args.topics, still, args.kept, args.build_workers)
            results["models"][model] = r
            w = r["with_output_bag"]
            print(f"{model:17s} {w['messages_per_s']:9.0f} msg/s with output bag "
                  f"({w['seconds']:.1f} s, {w['output_bag_mib']} MiB out); analyses "
                  f"{w['analyses']}, deadband {w['deadband_skipped']}; maxrss "
                  f"{w['maxrss_mib']} MiB (+{w['maxrss_increase_mib']} MiB during the run)")
            if "csv_only" in r:
                print(f"{'':17s} {r['csv_only']['messages_per_s']:9.0f} msg/s CSV only "
                      f"({r['csv_only']['seconds']:.1f} s)")
            if "csv_build_workers" in r:
                b = r["csv_build_workers"]
                print(f"{'':17s} {b['messages_per_s']:9.0f} msg/s CSV only, tables built by "
                      f"{args.build_workers} processes ({b['seconds']:.1f} s: "
                      f"{r['csv_only']['seconds'] / b['seconds']:.2f} times faster; "
                      f"{'the same' if b['same_csv'] else 'a DIFFERENT'} CSV)")
            for label, what in (("csv_storing", "CSV only, keeping its tables (empty store)"),
                                ("csv_from_kept", "CSV only, from the tables kept")):
                if label in r:
                    print(f"{'':17s} {r[label]['messages_per_s']:9.0f} msg/s {what} "
                          f"({r[label]['seconds']:.1f} s)")
            if "topics_subset" in r:
                t = r["topics_subset"]
                print(f"{'':17s} {t['messages_per_s']:9.0f} msg/s with an output bag of "
                      f"{' '.join(args.topics)} ({t['seconds']:.1f} s, "
                      f"{t['output_bag_mib']} MiB out)")
            for label, what in (("still_with_output_bag", "with output bag"),
                                ("still_csv_only", "CSV only")):
                if label in r:
                    print(f"{'':17s} {r[label]['messages_per_s']:9.0f} msg/s {what}, every "
                          f"current in the deadband ({r[label]['seconds']:.1f} s, "
                          f"{r[label]['analyses']} analysis)")
            if "tracemalloc_peak_mib" in r:
                t = r["tracemalloc_peak_mib"]
                print(f"{'':17s} tracemalloc peak {t['peak_mib']} MiB over {t['messages']} "
                      "messages")
            if "profile_ms_per_message" in r:
                for name, v in r["profile_ms_per_message"].items():
                    print(f"    {name:28s} {v['ms_per_message']:7.3f} ms/msg "
                          f"({100 * v['share']:4.1f} % of profiled time)")
        taut = results["models"].get("taut")
        if taut:
            rate = taut["with_output_bag"]["messages_per_s"]
            verdict = "meets" if rate >= GOAL_TAUT else "misses"
            print(f"taut: {rate:.0f} msg/s {verdict} the {GOAL_TAUT:.0f} msg/s goal")
        if args.json:
            Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
