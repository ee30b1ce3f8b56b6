"""Results of a replay or a live recording: load, summarise, plot.

:func:`load_results` reads either the CSV of ``cable-buoy replay --csv`` or an
output bag (offline replay or a recording of the live node: the
``/mooring_monitor/*`` topics and ``/diagnostics``) into plain numpy arrays;
:func:`summarize` condenses them (updates, tension and frequency ranges, VIV
warning intervals); :func:`plot_results` draws current, tensions and the
lowest natural frequencies against time with the VIV-warning intervals shaded
(matplotlib, Agg backend: no display needed).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cable_buoy_ros.bags.bag_io import BagError, BagReader, atomic_path, fq_topic

__all__ = ["Results", "load_results", "summarize", "format_summary", "plot_results",
           "viv_intervals"]

_NS = 1_000_000_000


@dataclass
class Results:
    """Time series of published analyses (``time`` in s since the epoch).

    ``viv_time``/``viv_active``: the VIV warning state over time (from the
    diagnostics, or per CSV row).
    """

    time: np.ndarray
    current_east: np.ndarray
    current_north: np.ndarray
    tension_buoy: np.ndarray
    tension_anchor: np.ndarray
    in_plane_hz: np.ndarray      # (n, k)
    out_of_plane_hz: np.ndarray  # (n, k)
    viv_time: np.ndarray
    viv_active: np.ndarray
    source: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.current_east, self.current_north)

    @property
    def updates(self) -> int:
        return int(len(self.time))


def _pad(rows: list[list[float]]) -> np.ndarray:
    width = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


def _load_csv(path: Path) -> Results:
    t, e, n, tb, ta, fi, fo, vt, va = ([] for _ in range(9))
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            cols = reader.fieldnames or []
            needed = {"time", "current_east", "current_north", "viv_state"}
            if not needed <= set(cols):
                raise BagError(f"not a replay CSV: columns {', '.join(sorted(needed))} "
                               "are required", path=path)
            fin = [c for c in cols if c.startswith("in_plane_hz_")]
            fout = [c for c in cols if c.startswith("out_of_plane_hz_")]
            for line, row in enumerate(reader, 2):
                try:
                    time = float(row["time"])
                    vt.append(time)
                    va.append(row["viv_state"] == "warning")
                    if row.get("outcome") not in (None, "ok") or not row.get("tension_buoy"):
                        continue  # analysis columns repeat the last good one: keep new ones
                    t.append(time)
                    e.append(float(row["current_east"]))
                    n.append(float(row["current_north"]))
                    tb.append(float(row["tension_buoy"]))
                    ta.append(float(row["tension_anchor"]))
                    fi.append([float(row[c]) if row[c] else math.nan for c in fin])
                    fo.append([float(row[c]) if row[c] else math.nan for c in fout])
                except (TypeError, ValueError) as exc:
                    raise BagError(f"bad value on line {line}: {exc}", path=path) from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise BagError(f"cannot read CSV: {exc}", path=path) from None
    return Results(np.array(t), np.array(e), np.array(n), np.array(tb), np.array(ta),
                   _pad(fi), _pad(fo), np.array(vt), np.array(va, dtype=bool),
                   source=str(path))


def _load_bag(path: Path, node: str = "/mooring_monitor") -> Results:
    from cable_buoy_ros.monitor.cdr import equilibrium_from_message

    eq_topic = fq_topic(f"{node}/equilibrium")
    in_topic = fq_topic(f"{node}/in_plane_frequencies")
    out_topic = fq_topic(f"{node}/out_of_plane_frequencies")
    diag_topic = "/diagnostics"
    t, e, n, tb, ta, fi, fo, vt, va = ([] for _ in range(9))
    with BagReader(path, {eq_topic: "std_msgs/msg/Float64MultiArray",
                          in_topic: "std_msgs/msg/Float64MultiArray",
                          out_topic: "std_msgs/msg/Float64MultiArray",
                          diag_topic: "diagnostic_msgs/msg/DiagnosticArray"}) as reader:
        if eq_topic not in reader.topics:
            raise BagError(f"no {eq_topic} topic: not an output bag of the node "
                           f"(topics: {', '.join(sorted(reader.topics)) or 'none'})", path=path)
        wanted = [x for x in (eq_topic, in_topic, out_topic, diag_topic) if x in reader.topics]
        for bag_msg, msg in reader.decoded(wanted):
            if bag_msg.topic == eq_topic:
                try:
                    fields = equilibrium_from_message(msg)
                except ValueError as exc:     # the right type, another layout
                    raise BagError(f"unreadable equilibrium message: {exc}", path=path,
                                   topic=eq_topic, timestamp=bag_msg.timestamp) from None
                t.append(_equilibrium_stamp_s(fields))
                e.append(fields["current_east"])
                n.append(fields["current_north"])
                tb.append(fields["tension_buoy"])
                ta.append(fields["tension_anchor"])
            elif bag_msg.topic == in_topic:
                fi.append(list(msg.data))
            elif bag_msg.topic == out_topic:
                fo.append(list(msg.data))
            else:
                for status in msg.status:
                    if not status.name.startswith(fq_topic(node) + ": "):
                        continue
                    values = {kv.key: kv.value for kv in status.values}
                    if "VIV warning" in values:
                        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec / _NS
                        vt.append(stamp)
                        va.append(values["VIV warning"] == "active")
    # outputs of one update share its order: pair the k-th of each
    count = min(len(t), len(fi) or len(t), len(fo) or len(t))
    order = np.argsort(np.array(vt), kind="stable") if vt else np.array([], dtype=int)
    return Results(np.array(t[:count]), np.array(e[:count]), np.array(n[:count]),
                   np.array(tb[:count]), np.array(ta[:count]), _pad(fi[:count]),
                   _pad(fo[:count]), np.array(vt)[order] if vt else np.array([]),
                   np.array(va, dtype=bool)[order] if va else np.array([], dtype=bool),
                   source=str(path))


def _equilibrium_stamp_s(fields: dict) -> float:
    from cable_buoy_ros.monitor.cdr import equilibrium_stamp_ns
    if "stamp_sec" in fields:
        return equilibrium_stamp_ns(fields) / _NS
    return float(fields["stamp_s"])


def load_results(path: str | os.PathLike) -> Results:
    """Results from a replay CSV (``*.csv``) or an output bag (directory/.db3/.mcap)."""
    path = Path(path)
    if not path.exists():
        raise BagError("no such file or bag", path=path)
    if path.is_file() and path.suffix.lower() == ".csv":
        return _load_csv(path)
    return _load_bag(path)


def viv_intervals(results: Results) -> list[tuple[float, float]]:
    """(start, end) times [s] during which the VIV warning was active."""
    out = []
    start = None
    for time, active in zip(results.viv_time.tolist(), results.viv_active.tolist()):
        if active and start is None:
            start = time
        elif not active and start is not None:
            out.append((start, time))
            start = None
    if start is not None:
        out.append((start, float(results.viv_time[-1])))
    return out


def summarize(results: Results) -> dict:
    """Numbers for the demo/CLI summary."""
    def span(values) -> list[float] | None:
        values = np.asarray(values, dtype=float)
        values = values[np.isfinite(values)]
        return [float(values.min()), float(values.max())] if values.size else None

    intervals = viv_intervals(results)
    out = {
        "updates": results.updates,
        "start": float(results.time[0]) if results.updates else None,
        "end": float(results.time[-1]) if results.updates else None,
        "speed": span(results.speed),
        "tension_buoy": span(results.tension_buoy),
        "tension_anchor": span(results.tension_anchor),
        "in_plane_hz_1": span(results.in_plane_hz[:, 0]) if results.in_plane_hz.size else None,
        "out_of_plane_hz_1": span(results.out_of_plane_hz[:, 0])
        if results.out_of_plane_hz.size else None,
        "in_plane_hz_2": span(results.in_plane_hz[:, 1])
        if results.in_plane_hz.shape[1:] and results.in_plane_hz.shape[1] > 1 else None,
        "viv_intervals": intervals,
        "viv_seconds": float(sum(b - a for a, b in intervals)),
    }
    return out


def format_summary(summary: dict) -> str:
    def rng(key, unit, fmt="{:.1f}"):
        v = summary.get(key)
        return "n/a" if v is None else f"{fmt.format(v[0])} .. {fmt.format(v[1])} {unit}"

    lines = [f"updates           {summary['updates']}"]
    if summary["start"] is not None:
        lines.append(f"record            {(summary['end'] - summary['start']) / 3600:.2f} h of "
                     "analyses")
    lines += [
        f"current speed     {rng('speed', 'm/s', '{:.3f}')}",
        f"tension at buoy   {rng('tension_buoy', 'N')}",
        f"tension at anchor {rng('tension_anchor', 'N')}",
        f"in-plane f1       {rng('in_plane_hz_1', 'Hz', '{:.4f}')}",
        f"in-plane f2       {rng('in_plane_hz_2', 'Hz', '{:.4f}')}",
        f"out-of-plane f1   {rng('out_of_plane_hz_1', 'Hz', '{:.4f}')}",
    ]
    intervals = summary["viv_intervals"]
    start = summary["start"] or 0.0
    lines.append(f"VIV warning       {len(intervals)} interval(s), "
                 f"{summary['viv_seconds'] / 60:.1f} min in total")
    for a, b in intervals[:12]:
        lines.append(f"  {(a - start) / 3600:7.3f} h .. {(b - start) / 3600:7.3f} h "
                     f"({(b - a) / 60:.1f} min)")
    if len(intervals) > 12:
        lines.append(f"  ... and {len(intervals) - 12} more")
    return "\n".join(lines)


def plot_results(results: Results, out: str | os.PathLike, *, title: str | None = None,
                 modes: int = 2) -> Path:
    """Write the figure (PNG/SVG/PDF by suffix, :func:`save_image`); return its path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    image_format(out)
    if not results.updates:
        raise BagError("nothing to plot: no analyses", path=results.source)
    t0 = results.time[0]
    results = _break_gaps(results)
    hours = (results.time - t0) / 3600.0
    fig, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True,
                             constrained_layout=True)
    ax_v, ax_t, ax_f = axes
    ax_v.plot(hours, results.speed, color="k", lw=0.8, label="speed")
    ax_v.plot(hours, results.current_east, color="tab:blue", lw=0.5, alpha=0.7, label="east")
    ax_v.plot(hours, results.current_north, color="tab:green", lw=0.5, alpha=0.7,
              label="north")
    ax_v.set_ylabel("current [m/s]")
    ax_v.legend(loc="upper right", fontsize=8, ncol=3)
    ax_t.plot(hours, results.tension_buoy, color="tab:red", lw=0.8, label="at buoy")
    ax_t.plot(hours, results.tension_anchor, color="tab:purple", lw=0.8, label="at anchor")
    ax_t.set_ylabel("tension [N]")
    ax_t.legend(loc="upper right", fontsize=8, ncol=2)
    styles = ["-", "--", ":", "-."]
    for k in range(min(modes, results.in_plane_hz.shape[1] if results.in_plane_hz.ndim > 1
                       else 0)):
        ax_f.plot(hours, results.in_plane_hz[:, k], color="tab:blue", lw=0.8,
                  ls=styles[k % 4], label=f"in-plane f{k + 1}")
    for k in range(min(modes, results.out_of_plane_hz.shape[1]
                       if results.out_of_plane_hz.ndim > 1 else 0)):
        ax_f.plot(hours, results.out_of_plane_hz[:, k], color="tab:orange", lw=0.8,
                  ls=styles[k % 4], label=f"out-of-plane f{k + 1}")
    ax_f.set_ylabel("natural frequency [Hz]")
    ax_f.set_xlabel(f"time [h] since {_utc(t0)}")
    ax_f.legend(loc="upper right", fontsize=8, ncol=2)
    intervals = viv_intervals(results)
    for ax in axes:
        for a, b in intervals:
            ax.axvspan((a - t0) / 3600.0, (b - t0) / 3600.0, color="tab:red", alpha=0.15,
                       lw=0)
        ax.grid(True, alpha=0.3)
    if intervals:
        from matplotlib.patches import Patch
        handles, labels = ax_v.get_legend_handles_labels()
        ax_v.legend(handles + [Patch(color="tab:red", alpha=0.15)], labels + ["VIV warning"],
                    loc="upper right", fontsize=8, ncol=4)
    fig.suptitle(title or f"Mooring monitor: {Path(results.source).name}")
    try:
        return save_image(fig, out, dpi=110)
    finally:
        plt.close(fig)


def image_format(out: str | os.PathLike) -> str:
    """The image format ``out``'s suffix names, checked before anything is drawn:
    BagError (one line) for a suffix matplotlib cannot write (none, or ``.xyz``) or a
    directory at ``out``."""
    from matplotlib.figure import Figure

    out = Path(out)
    formats = Figure().canvas.get_supported_filetypes()
    suffix = out.suffix.lower().lstrip(".")
    if suffix not in formats:
        raise BagError(f"cannot write an image of type {suffix or '(no suffix)'!r}: the "
                       f"suffix must be one of .{', .'.join(sorted(formats))}", path=out)
    if out.is_dir():
        raise BagError("output is a directory: not replaced", path=out)
    return suffix


def save_image(figure, out: str | os.PathLike, dpi: int) -> Path:
    """Write a matplotlib ``figure`` to ``out`` atomically, in the format its suffix names
    (:func:`image_format`)."""
    suffix = image_format(out)
    with atomic_path(out) as temporary:
        figure.savefig(temporary, format=suffix, dpi=dpi)
    return Path(out)


def _break_gaps(results: Results) -> Results:
    """Insert NaN rows at gaps much longer than the usual spacing, so lines do not bridge
    them (a silent sensor, or analyses the live node coalesced away)."""
    t = results.time
    if len(t) < 3:
        return results
    dt = np.diff(t)
    limit = max(30.0, 20.0 * float(np.median(dt)))
    gaps = np.nonzero(dt > limit)[0]
    if not gaps.size:
        return results

    def split(a):
        a = np.asarray(a, dtype=float)
        filler = np.full((1,) + a.shape[1:], np.nan)
        return np.insert(a, gaps + 1, filler, axis=0)

    return Results(split(t), split(results.current_east), split(results.current_north),
                   split(results.tension_buoy), split(results.tension_anchor),
                   split(results.in_plane_hz), split(results.out_of_plane_hz),
                   results.viv_time, results.viv_active, results.source, results.meta)


def _utc(seconds: float) -> str:
    from datetime import datetime, timezone
    return datetime.fromtimestamp(seconds, tz=timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
