"""How fast a columnar CSV replay could be at best, next to the replay as it is.

    python benchmarks/bench_replay_bound.py [--hours 24] [--models full] [--repeat 5]

Issue 11 asks for 30 000 msg/s replaying a 24 h, 1 Hz record to CSV with the default
model.  The replay takes each message through the node's own decisions
(:class:`cable_buoy_ros.monitor.monitor.Monitor`, one code path for node and replay), so
it pays per message what the node pays per update.  The only other design is columnar:
whole chunks of currents through array operations, which needs a second implementation
of the monitor's decisions.  This script measures the lower bound of such a design on the
same record, so the choice rests on numbers:

1. the record (make-sample-bag, mcap) is replayed to CSV once with a table store of its
   own, which builds and keeps the fast path's tables (the time it takes is what a cold
   replay pays for the tables);
2. the CSV replay from the kept tables, timed ``--repeat`` times (median);
3. the parts of a columnar replay that arrays can do, each timed ``--repeat`` times on all
   the record's currents (median), from the same kept table: reading the bag, decoding
   the currents, the deadband (a loop: each current is compared with the last one
   analysed), finding each speed's piece, the Chebyshev sums (one matrix product per
   piece), the shedding screen as arrays (no assessment objects), the MAC matrices of
   consecutive analyses (the full model's mode tracking, without the assignment), and
   formatting the CSV rows.

Their sum is a lower bound: it leaves out the fast path's certification (the closed-form
and screen decision margins, and the direct computation where they fail), the VIV
hysteresis and the diagnostics' status per row, parameter messages, and writing the file.
The bound in msg/s is printed with its ratio to the replay as it is.  One BLAS thread, as
the replay runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cable_buoy_ros.bags.bag_io import BagReader  # noqa: E402
from cable_buoy_ros.bags import replay  # noqa: E402
from cable_buoy_ros.bags.replay import (CURRENT_TYPE, config_from_params_file,  # noqa: E402
                                        replay_bag)
from cable_buoy_ros.bags.sample_bag import write_sample_bag  # noqa: E402
from cable_buoy_ros.bags.sample_record import SampleRecordConfig  # noqa: E402
from cable_buoy_ros.monitor.monitor import Monitor  # noqa: E402
from cable_buoy_ros.monitor.table_store import store_for  # noqa: E402
from cable_buoy_ros.monitor.threads import limit_blas_threads  # noqa: E402
from cable_buoy_ros.physics import speed_table, viv  # noqa: E402
from cable_buoy_ros.physics.full import SHAPE_POINTS  # noqa: E402
from cable_buoy_ros.ros.messages import current_from_cdr  # noqa: E402

GOAL = 30_000.0  # msg/s, issue 11


def _median_seconds(function, repeat: int):
    """(median wall time [s], the last result) of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - started)
    return statistics.median(times), result


class ColumnarParts:
    """The array-friendly parts of a columnar CSV replay of ``bag`` with ``table``."""

    def __init__(self, bag: Path, monitor: Monitor, table: speed_table.SpeedTable) -> None:
        self.bag, self.monitor, self.table = bag, monitor, table
        self.deadband = monitor.deadband

    def read(self):
        with BagReader(self.bag, {"/current": CURRENT_TYPE}) as reader:
            return [(message.timestamp, message.data) for message in reader.messages(["/current"])]

    def decode(self, raw):
        values = [current_from_cdr(data) for _, data in raw]
        return (np.array([v[0] for v in values]), np.array([v[1] for v in values]),
                np.array([timestamp for timestamp, _ in raw]))

    def within_deadband(self, east, north):
        analysed = []
        last_east = last_north = None
        for e, n in zip(east.tolist(), north.tolist()):
            fresh = last_east is None or math.hypot(e - last_east, n - last_north) > self.deadband
            if fresh:
                last_east, last_north = e, n
            analysed.append(fresh)
        return np.array(analysed)

    def pieces(self, speeds):
        return [self.table._piece(speed) for speed in speeds.tolist()]

    def chebyshev(self, speeds, pieces):
        """(piece, indices, values) per piece: the table's columns at those speeds."""
        members: dict[int, tuple] = {}
        for index, piece in enumerate(pieces):
            if piece is not None:
                members.setdefault(id(piece), (piece, []))[1].append(index)
        groups = []
        for piece, indices in members.values():
            x = np.clip([piece.x(speed) for speed in speeds[indices].tolist()], -1.0, 1.0)
            basis = np.cos(np.arccos(x)[:, None] * np.arange(speed_table.NODES))
            groups.append((piece, indices, basis @ piece.coefficients))
        return groups

    def screen(self, speeds, groups):
        system, settings = self.monitor.system, self.monitor.settings
        columns = []
        for piece, indices, values in groups:
            at = piece.layout.slices
            normal_speed = values[:, piece.layout.scalars][:, 4]
            speed = speeds[indices]
            sources = (
                viv.SheddingSource("cable", system.cable.diameter, normal_speed,
                                   settings.strouhal_cable * normal_speed / system.cable.diameter),
                viv.SheddingSource("buoy", system.buoy.diameter, speed,
                                   settings.strouhal_buoy * speed / system.buoy.diameter))
            spectra = viv._rows_of_equal_width(
                viv.ModeFrequencies(np.array(piece.window_lists[0]), values[:, at["in_plane_window"]]),
                viv.ModeFrequencies(np.array(piece.window_lists[1]),
                                    values[:, at["out_of_plane_window"]]))
            order = [(source, family, multiple) for source in sources
                     for _, family, multiple in viv.DIRECTIONS]
            columns.append(viv._screen(
                np.concatenate([multiple * s.shedding_hz for s, _, multiple in order]),
                np.concatenate([np.asarray(s.flow_speed) for s, _, _ in order]),
                np.array([s.diameter for s, _, _ in order]).repeat(len(indices)), settings.band,
                np.concatenate([spectra[family][0] for _, family, _ in order]),
                np.concatenate([spectra[family][1] for _, family, _ in order])))
        return columns

    def mode_tracking(self, groups):
        """MAC matrices of each analysis's shapes against the previous one's (per piece)."""
        matrices = []
        for piece, _, values in groups:
            at = piece.layout.slices
            for name, width in (("in_plane_shapes", 2 * SHAPE_POINTS),
                                ("out_of_plane_shapes", SHAPE_POINTS)):
                if name not in at:
                    continue
                shapes = values[:, at[name]].reshape(len(values), -1, width)
                product = np.einsum("nia,nja->nij", shapes[1:], shapes[:-1])
                norms = np.einsum("nia,nia->ni", shapes, shapes)
                matrices.append(product ** 2 / norms[1:, :, None] / norms[:-1, None, :])
        return matrices

    def csv_rows(self, east, north, now):
        """The rows in the replay's own format (``replay._ROW``, ``replay._utc_text``), the
        analysis cells formatted as its CSV formats them (placeholder numbers)."""
        count = self.monitor.settings.mode_count
        analysis_cells = "%.9f," + ",".join(["%.10g"] * (4 + 2 * count))
        numbers = np.random.default_rng(0).random((len(east), 4 + 2 * count)).tolist()
        text = io.StringIO()
        write = text.write
        for t, e, n, cells in zip(now.tolist(), east.tolist(), north.tolist(), numbers):
            write(replay._ROW % (t / 1e9, replay._utc_text(t), "current", "analysed", e, n,
                                 math.hypot(e, n), math.degrees(math.atan2(n, e)),
                                 analysis_cells % (t / 1e9, *cells), "clear", "", "", 0))
        return text


def _largest_difference(table, east, north, groups) -> float:
    """Largest relative difference of the Chebyshev sums' frequencies from the fast path's
    (``SpeedTable.analyze``), over every 50th current of each piece: the bound computes
    what the replay computes."""
    largest = 0.0
    for piece, indices, values in groups:
        at = piece.layout.slices
        for row in range(0, len(indices), 50):
            analysis = table.analyze(east[indices[row]], north[indices[row]])
            if analysis is None:     # declined by the certification, not timed here
                continue
            for name, published in (("in_plane_hz", analysis.in_plane_hz),
                                    ("out_of_plane_hz", analysis.out_of_plane_hz)):
                ours = values[row, at[name]]
                largest = max(largest, float(np.max(np.abs(ours - published) / published)))
    return largest


def run(model: str, bag: Path, workdir: Path, repeat: int) -> dict:
    config = config_from_params_file(REPO / "config" / "table1.yaml")
    config.parameters["modes.model"] = model
    config = dataclasses.replace(config, options={
        **config.options, "table_store": str(workdir / f"tables_{model}")})
    csv = workdir / f"{model}.csv"
    started = time.perf_counter()
    result = replay_bag(bag, None, config, csv_path=csv, progress=False, overwrite=True)
    cold = time.perf_counter() - started
    messages = result.messages_read
    kept, _ = _median_seconds(
        lambda: replay_bag(bag, None, config, csv_path=csv, progress=False, overwrite=True),
        repeat)
    monitor = Monitor(config.parameters, config.options, start_ns=0)
    table = store_for(config.options["table_store"]).load(monitor.system, monitor.settings)
    parts = ColumnarParts(bag, monitor, table)
    timed = {}
    timed["read the bag"], raw = _median_seconds(parts.read, repeat)
    timed["decode the currents"], (east, north, now) = _median_seconds(
        lambda: parts.decode(raw), repeat)
    timed["deadband (loop)"], analysed = _median_seconds(
        lambda: parts.within_deadband(east, north), repeat)
    speeds = np.hypot(east, north)[analysed]
    timed["find the pieces"], pieces = _median_seconds(lambda: parts.pieces(speeds), repeat)
    timed["Chebyshev sums"], groups = _median_seconds(
        lambda: parts.chebyshev(speeds, pieces), repeat)
    timed["shedding screen (arrays)"], _ = _median_seconds(
        lambda: parts.screen(speeds, groups), repeat)
    if model == "full":
        timed["MAC of consecutive analyses"], _ = _median_seconds(
            lambda: parts.mode_tracking(groups), repeat)
    timed["CSV rows"], _ = _median_seconds(lambda: parts.csv_rows(east, north, now), repeat)
    bound = sum(timed.values())
    return {"same_as_fast_path": _largest_difference(table, east[analysed], north[analysed],
                                                     groups),
            "messages": messages, "analysed": int(analysed.sum()),
            "uncovered": sum(piece is None for piece in pieces),
            "cold_s": cold, "kept_s": kept, "parts_s": timed, "bound_s": bound}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=24.0)
    parser.add_argument("--models", nargs="+", default=["full"],
                        choices=["variable_tension", "full"])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_replay_bound_") as tmp, \
            limit_blas_threads(1):
        workdir = Path(tmp)
        bag = workdir / "record"
        write_sample_bag(bag, SampleRecordConfig(hours=args.hours), storage="mcap")
        for model in args.models:
            r = run(model, bag, workdir, args.repeat)
            n = r["messages"]
            print(f"{model}: {n} messages ({args.hours:g} h at 1 Hz), {r['analysed']} "
                  f"analysed, {r['uncovered']} of them outside the kept table's pieces; the bound's "
                  f"frequencies within {r['same_as_fast_path']:.1e} of the fast path's")
            print(f"  replay to CSV, building its tables    {r['cold_s']:7.1f} s "
                  f"{n / r['cold_s']:8.0f} msg/s")
            print(f"  replay to CSV, from the kept tables   {r['kept_s']:7.1f} s "
                  f"{n / r['kept_s']:8.0f} msg/s  (median of {args.repeat})")
            print("  a columnar replay's array-friendly parts, medians [us/msg]:")
            for name, seconds in r["parts_s"].items():
                print(f"    {name:32s} {1e6 * seconds / n:6.2f}")
            bound = r["bound_s"]
            print(f"    {'sum (lower bound)':32s} {1e6 * bound / n:6.2f}  -> at most "
                  f"{n / bound:.0f} msg/s, {r['kept_s'] / bound:.1f}x the replay from kept "
                  f"tables; the goal {GOAL:.0f} msg/s leaves "
                  f"{1e6 / GOAL - 1e6 * bound / n:.1f} us/msg for the rest")
            print(f"  the cold replay's table building alone exceeds the goal's "
                  f"{n / GOAL:.1f} s for this record: {r['cold_s'] - r['kept_s']:.1f} s more "
                  "than from the kept tables")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
