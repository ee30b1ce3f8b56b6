"""Offline replay: run a recorded bag through exactly the node's computation.

``cable-buoy replay IN_BAG OUT_BAG`` reads the bag message by message, feeds
each ``current`` / ``buoy_parameters`` message to a
:class:`cable_buoy_ros.monitor.monitor.Monitor` configured like the node (same params
file), and writes what the ``mooring_monitor`` node publishes for that input
-- serialized by the same :mod:`cable_buoy_ros.monitor.cdr` encoder -- into the
output bag, at the input message's bag timestamp:

* what :class:`cable_buoy_ros.monitor.monitor.Monitor` returns for each input
  -- an analysis's seven outputs, ``/mooring_monitor/in_plane_frequencies``, ...,
  ``/mooring_monitor/markers`` (stamped with the input current's header stamp),
  and ``/diagnostics`` when the level or message changes -- encoded by
  :func:`cable_buoy_ros.monitor.cdr.encode`, exactly as the node carries them out;
* the diagnostics ticks: the node's timer runs on its clock, which during replay
  is the record's clock (the bag timestamp of the message being processed), so
  the replay ticks at every whole ``diagnostic_updater.period`` from one input
  to the next (a silent sensor shows up as STALE statuses, as live); a tick at
  the time of an input comes after it (live, their order is a race).

Differences from a live node, by design: the node coalesces currents that
arrive faster than it can analyse them (only the newest is analysed), the
replay analyses every message; the node's start-up status (before any
input) is not written.

The input topics are copied to the output bag unchanged, as ``ros2 bag
record -a`` on the live system would have them, so the output alone can be
plotted.

``ReplayConfig.topics`` (``cable-buoy replay --topics``) writes only some of the
node's outputs, named as in :data:`OUTPUT_NAMES` (the analysis topics relative to
the node, and ``diagnostics``); the default, None, writes all of them.  Only the
written topics are declared in the output bag, each written message is the one the
full replay writes (same bytes, timestamp and order), and the monitor's decisions do
not change.  A publication none of whose topics is written is not encoded (the
diagnostics, or a whole analysis); the seven outputs of an analysis are encoded
together by :func:`cdr.encode` and those not written are dropped.  The input topics
and the CSV are not affected.

``csv`` writes one row per current message (and per parameter re-analysis): the
measured current and the published (last good) analysis.

Speed without a second code path: the bag is processed in chunks of
:data:`CHUNK_MESSAGES` messages.  The currents of a chunk (up to the next
``buoy_parameters`` message) are analysed ahead in one vectorised call
(:class:`BatchedAnalyze`), the monitor then takes them one by one and makes
every decision as in the node, the outputs are serialized in one batch by
:mod:`cable_buoy_ros.monitor.cdr` -- the encoder the node publishes with -- and
written with :meth:`BagWriter.write_many`.

Streaming: constant memory whatever the record's length (one chunk at a
time); the output bag and CSV are written to temporary files next to their
targets and renamed only on success (nothing is left behind on an error or
Ctrl-C).
"""

from __future__ import annotations

import contextlib
import functools
import gc
import io
import math
import os
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from cable_buoy_ros.monitor import cdr
from cable_buoy_ros.ros import messages
from cable_buoy_ros import physics
from cable_buoy_ros.bags.bag_io import (STORAGE_FORMATS, BagError, BagReader, BagWriter,
                                        atomic_path, check_outputs, fq_topic, qos_latched)
from cable_buoy_ros.monitor.monitor import OPTION_SPECS, Monitor, check_node_parameters
from cable_buoy_ros.monitor.table_store import TableStore, store_for
from cable_buoy_ros.monitor.threads import (DEFAULT_BLAS_THREADS, limit_blas_threads,
                                            table_builders)
from cable_buoy_ros.physics import InfeasibleSystemError, ParameterError

__all__ = ["ReplayConfig", "ReplayResult", "Replayer", "BatchedAnalyze", "replay_bag",
           "config_from_params_file", "output_topics", "OUTPUT_NAMES", "CURRENT_TYPE",
           "PARAMS_TYPE", "CSV_COLUMNS_BASE", "CHUNK_MESSAGES"]

CURRENT_TYPE = "geometry_msgs/msg/TwistStamped"
PARAMS_TYPE = "std_msgs/msg/String"
NODE_NAME = "mooring_monitor"
_NS = 1_000_000_000

_OUTPUT_TYPES = (
    ("in_plane_frequencies", "std_msgs/msg/Float64MultiArray"),
    ("out_of_plane_frequencies", "std_msgs/msg/Float64MultiArray"),
    ("equilibrium", "std_msgs/msg/Float64MultiArray"),
    ("cable_shape", "nav_msgs/msg/Path"),
    ("markers", "visualization_msgs/msg/MarkerArray"),
    ("in_plane_damping_ratios", "std_msgs/msg/Float64MultiArray"),
    ("out_of_plane_damping_ratios", "std_msgs/msg/Float64MultiArray"),
)


OUTPUT_NAMES: tuple[str, ...] = cdr.ANALYSIS_TOPICS + ("diagnostics",)
"""Names of the node's outputs for :attr:`ReplayConfig.topics`, in publication order: the
analysis topics relative to the node (``~/equilibrium`` is ``equilibrium``) and
``diagnostics`` for ``/diagnostics``."""


def output_topics(node_name: str = NODE_NAME, namespace: str = "",
                  names: Sequence[str] | None = None) -> dict[str, str]:
    """The node's output topics, fully qualified, in publication order -> type.

    Parameters
    ----------
    node_name, namespace : str
        The node's name and namespace.
    names : sequence of str, optional
        Only the outputs of these :data:`OUTPUT_NAMES` (default: all).

    Returns
    -------
    dict of str to str
        Fully qualified topic -> message type.
    """
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    topics = [(f"{ns}/{node_name}/{name}", msgtype) for name, msgtype in _OUTPUT_TYPES]
    topics.append((cdr.DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray"))
    return {topic: msgtype for name, (topic, msgtype) in zip(OUTPUT_NAMES, topics)
            if names is None or name in names}


@dataclass
class ReplayConfig:
    """How the node is configured (physics parameters, monitor options, name, topics) and
    which of its outputs the replay writes.

    ``topics`` names the outputs written to the output bag (:data:`OUTPUT_NAMES`), None
    (the default) all of them; it is kept in publication order without repeats.

    Raises
    ------
    ParameterError
        ``topics`` is a string, empty, or names an unknown output (the message names it
        and lists the valid ones).
    """

    parameters: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    current_topic: str = "/current"
    parameters_topic: str = "/buoy_parameters"
    node_name: str = NODE_NAME
    namespace: str = ""
    ticks: bool = True   # the diagnostics timer (off: only the input-driven publications)
    topics: tuple[str, ...] | None = None   # outputs written to the bag (None: all)

    def __post_init__(self) -> None:
        if self.topics is None:
            return
        if isinstance(self.topics, str):
            raise ParameterError(f"topics must be a sequence of output names, not the "
                                 f"string {self.topics!r}")
        names = tuple(self.topics)
        unknown = [name for name in names if name not in OUTPUT_NAMES]
        if unknown:
            raise ParameterError(
                f"unknown output topic{'s' if len(unknown) > 1 else ''} "
                f"{', '.join(map(repr, unknown))} (valid: {', '.join(OUTPUT_NAMES)})")
        if not names:
            raise ParameterError("topics names no output (None writes all of them)")
        self.topics = tuple(name for name in OUTPUT_NAMES if name in names)


def config_from_params_file(path: str | os.PathLike | None, **overrides) -> ReplayConfig:
    """ReplayConfig from a ROS params file, split (and unknown names rejected) as the node
    does."""
    if path is None:
        return ReplayConfig(**overrides)
    from cable_buoy_ros.monitor.params_file import load_params_file
    split = check_node_parameters(load_params_file(path))
    return ReplayConfig(parameters=split.model, options=split.options, **overrides)


CSV_COLUMNS_BASE = (
    "time", "time_utc", "cause", "outcome", "current_east", "current_north", "speed",
    "heading_deg", "analysis_stamp", "tension_buoy", "tension_anchor", "angle_buoy_deg",
    "angle_anchor_deg",
)


@dataclass
class ReplayResult:
    """What a replay did (counts per input/outcome, output messages per topic)."""

    inputs: dict = field(default_factory=dict)
    outcomes: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    monitor_counts: dict = field(default_factory=dict)
    messages_read: int = 0
    seconds: float = 0.0
    first_stamp_ns: int | None = None
    last_stamp_ns: int | None = None
    out_bag: str | None = None
    csv: str | None = None
    table_store_problems: list = field(default_factory=list)   # files unreadable/unwritten

    @property
    def rate(self) -> float:
        return self.messages_read / self.seconds if self.seconds > 0 else float("nan")


class BatchedAnalyze:
    """:func:`physics.analyze` answered from a batch computed ahead.

    :meth:`prepare` runs :func:`physics.analyze_batch` (one vectorised solve for
    taut; for the other models through the fast path where its pieces are built, by the
    parameter set's :class:`physics.TableOnDemand`, kept across batches) for the currents
    about to arrive that the monitor will analyse; with a :class:`TableStore`, a parameter
    set's table starts from the pieces stored for it, and :meth:`keep` stores those built
    since (at a parameter change and at the end of the replay).  A call with the same
    system and settings and one of those currents returns that analysis,
    anything else (a re-analysis after a parameter update, a batch that
    failed because one current was infeasible) is computed on the spot by
    :func:`physics.analyze`, errors included.  The monitor keeps making
    every decision.  ``workers`` evaluates the direct computations of a table's build
    (:class:`physics.SpeedTable`'s; :func:`table_builders`).
    """

    def __init__(self, store: TableStore | None = None, workers: Callable = map) -> None:
        self._for: tuple | None = None
        self._ready: dict[tuple[float, float], Any] = {}
        self._demand: physics.TableOnDemand | None = None
        self._store = store
        self._workers = workers
        self._kept: tuple = (0, {})   # what the store has of the table in use (see keep)

    def prepare(self, system, settings, currents: list[tuple[float, float]]) -> None:
        if self._for is None or system != self._for[0] or settings != self._for[1]:
            # one table at a time: bounded memory
            self.keep()
            stored = None
            if self._store is not None and settings.model != "taut":
                stored = self._store.load(system, settings)
            self._kept = (0, {}) if stored is None else _kept_state(stored)
            self._demand = physics.TableOnDemand(system, settings, stored, self._workers)
        self._for = (system, settings)
        self._ready = {}
        if not currents:
            return
        east, north = zip(*currents)
        try:
            analyses = physics.analyze_batch(system, east, north, settings, self._demand)
        except (InfeasibleSystemError, ParameterError):
            return  # one by one below, so each current gets its own outcome
        self._ready = {(a.current_east, a.current_north): a for a in analyses}

    @property
    def store_problems(self) -> list[str]:
        """Files of the store that could not be read or written (one line each)."""
        return list(self._store.problems) if self._store is not None else []

    def keep(self) -> None:
        """Store the table in use if it has pieces, or counts of currents met, the store
        has not (with a store)."""
        table = self.table
        if self._store is not None and table is not None and \
                _kept_state(table) != self._kept:
            self._store.save(table)
            self._kept = _kept_state(table)

    @property
    def table(self) -> physics.SpeedTable | None:
        """The fast path of the parameter set in use (None before its
        :data:`physics.PIECE_AFTER` currents, and for taut)."""
        return self._demand.table if self._demand is not None else None

    def __call__(self, system, east: float, north: float, settings):
        if self._for is not None and system is self._for[0] and settings is self._for[1]:
            found = self._ready.get((east, north))
            if found is not None:
                return found
        return physics.analyze(system, east, north, settings)


def _kept_state(table: physics.SpeedTable) -> tuple:
    return table.built_count, dict(table.currents_met)


def _table_store(options) -> TableStore | None:
    """The store of the ``table_store`` option (None when empty)."""
    directory = OPTION_SPECS["table_store"].validate(options.get("table_store", ""))
    try:
        return store_for(directory)
    except OSError as exc:
        raise ParameterError(f"table_store = {directory!r}: cannot create the "
                             f"directory ({exc.strerror or exc})") from None


class Replayer:
    """The node's decisions for a stream of input messages, as serialized publications.

    Inputs go in through :meth:`copy_input`, :meth:`on_current` and
    :meth:`on_parameters`; each is handed to the :class:`Monitor` (its analysis
    computed at once, :meth:`Monitor.settle`) and the publications of its
    :class:`~cable_buoy_ros.monitor.monitor.Step` are kept, at the input's bag
    timestamp, until :meth:`drain` encodes them all in one batch
    (:func:`cdr.encode`) and returns ``(topic, timestamp_ns, cdr_bytes)`` in the
    node's publication order, of the topics ``config.topics`` writes (a publication
    with none of them is neither counted nor encoded).  ``row`` (optional) receives
    ``(monitor, now_ns, cause, outcome, east, north, update)`` after every current and
    parameter re-analysis (the CSV's rows).  With ``publish=False`` the publications are
    counted (:attr:`published`) but not encoded: a CSV-only replay does not pay
    for output nobody reads.  ``workers`` builds the fast path's tables
    (:class:`BatchedAnalyze`).
    """

    def __init__(self, config: ReplayConfig, row: Callable[..., None] | None = None,
                 publish: bool = True, workers: Callable = map) -> None:
        self.config = config
        self.row = row
        self.publish = publish
        try:
            self.analyze = BatchedAnalyze(_table_store(config.options), workers)
            self.monitor = Monitor(config.parameters, config.options, start_ns=0,
                                   node_name=config.node_name, namespace=config.namespace,
                                   analyze=self.analyze)
        except (ParameterError, InfeasibleSystemError) as exc:
            raise BagError(f"invalid configuration: {exc}") from None
        written = output_topics(config.node_name, config.namespace, config.topics)
        # the topic names of cdr.encode -> the fully qualified topics written
        self._topic = {name: topic for name, topic in zip(
            cdr.ANALYSIS_TOPICS + (cdr.DIAGNOSTICS_TOPIC,),
            output_topics(config.node_name, config.namespace)) if topic in written}
        self._analysis_topics = [t for t in written if t != cdr.DIAGNOSTICS_TOPIC]
        self._diagnostics_topics = [t for t in written if t == cdr.DIAGNOSTICS_TOPIC]
        # diagnostics nobody encodes need no key/values
        self.monitor.include_status_values = publish and bool(self._diagnostics_topics)
        self._last_input_ns: int | None = None
        self._outbox: list[tuple[int, Any]] = []     # (timestamp, publication or input)
        self.outcomes: dict[str, int] = {}
        self.published: dict[str, int] = dict.fromkeys(written, 0)

    def _count(self, key: str) -> None:
        self.outcomes[key] = self.outcomes.get(key, 0) + 1

    def _carry_out(self, step, now_ns: int) -> None:
        for publication in step.publications:
            topics = (self._analysis_topics if hasattr(publication, "analysis")
                      else self._diagnostics_topics)
            for topic in topics:
                self.published[topic] += 1
            if self.publish and topics:
                self._outbox.append((now_ns, publication))

    def _timer(self, now_ns: int) -> None:
        """The diagnostics ticks from the previous input (included: the node's timer fires
        after it) up to ``now_ns`` (excluded: this input comes first)."""
        period = round(self.monitor.diagnostic_period * _NS)
        last = self._last_input_ns
        if self.config.ticks and last is not None and now_ns > last:
            tick = -(-last // period) * period
            while tick < now_ns:
                self._carry_out(self.monitor.on_tick(tick), tick)
                tick += period
        if last is None or now_ns > last:
            self._last_input_ns = now_ns

    def drain(self) -> list[tuple[str, int, bytes]]:
        """Everything published since the last call, serialized, in publication order."""
        publications = [item for _, item in self._outbox if not isinstance(item, tuple)]
        encoded = iter(cdr.encode(publications))
        published = []
        for stamp, item in self._outbox:
            if isinstance(item, tuple):          # an input copied as recorded
                published.append((item[0], stamp, item[1]))
            else:
                published.extend((self._topic[topic], stamp, data)
                                 for topic, data in next(encoded) if topic in self._topic)
        self._outbox = []
        return published

    # ----------------------------------------------------------------- inputs
    def copy_input(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """An input message as recorded, in order with the outputs."""
        self._outbox.append((timestamp_ns, (topic, data)))

    def prepare(self, currents: list[tuple[float, float]]) -> None:
        """Compute ahead the analyses of the currents about to arrive that the monitor will
        ask for (:meth:`Monitor.currents_to_analyse`)."""
        self.analyze.prepare(self.monitor.system, self.monitor.settings,
                             self.monitor.currents_to_analyse(currents))

    def on_current(self, east: float, north: float, stamp_ns: int, now_ns: int) -> None:
        """A current (TwistStamped values) received at node time ``now_ns`` (the bag timestamp)."""
        self._timer(now_ns)
        step = self.monitor.settle(self.monitor.on_current(east, north, stamp_ns, now_ns),
                                   now_ns)
        outcome = "deadband" if step.update is None else step.update.outcome
        self._count(outcome)
        self._carry_out(step, now_ns)
        if self.row is not None:
            self.row(self.monitor, now_ns, "current", outcome, east, north, step.update)

    def on_parameters(self, text: str, now_ns: int) -> None:
        """A ``buoy_parameters`` message (std_msgs/String data) received at ``now_ns``."""
        self._timer(now_ns)
        step = self.monitor.settle(self.monitor.on_parameters_message(text, now_ns), now_ns)
        self._count("parameters_accepted" if step.parameters.accepted
                    else "parameters_rejected")
        self._carry_out(step, now_ns)
        if step.update is not None and self.row is not None:
            east, north = step.update.current
            self.row(self.monitor, now_ns, "parameters", step.update.outcome, east, north,
                     step.update)


_g = "%.10g".__mod__   # a float's CSV text; bound, so a row's numbers cost no Python calls


def _utc_text(now_ns: int) -> str:
    seconds, fraction = divmod(now_ns, _NS)
    day, second = divmod(seconds, 86_400)
    minutes, second = divmod(second, 60)
    return (f"{_utc_date(day)}T{minutes // 60:02d}:{minutes % 60:02d}:{second:02d}"
            f".{fraction // 1_000_000:03d}Z")


@functools.lru_cache(maxsize=4)
def _utc_date(day: int) -> str:
    """The UTC date of day ``day`` since the epoch (a row's date changes once a day)."""
    return datetime.fromtimestamp(day * 86_400, tz=timezone.utc).strftime("%Y-%m-%d")


class _CsvSink:
    """Streams the replay's CSV: one row per current, and per parameter re-analysis.

    Each row holds the input (time, cause, outcome, the measured current),
    the published (last good) analysis and the VIV and status state after
    it.  The columns are fixed by the initial mode count; the frequencies of
    a later mode count are cut or left empty to fit.

    The rows are written as text, as :mod:`csv` writes them (``\\r\\n`` ends a row): no
    field ever needs quoting -- numbers, fixed words, and the triggers' ``:`` and ``;``
    lists of fixed names.
    """

    def __init__(self, handle: io.TextIOBase, mode_count: int) -> None:
        self.mode_count = mode_count
        self.columns = (list(CSV_COLUMNS_BASE)
                        + [f"in_plane_hz_{k}" for k in range(1, mode_count + 1)]
                        + [f"out_of_plane_hz_{k}" for k in range(1, mode_count + 1)]
                        + ["viv_state", "viv_event", "viv_triggers", "status_level"])
        self.write = handle.write
        self.write(",".join(self.columns) + _ROW_END)
        self.rows = 0
        # the analysis columns repeat until the next analysis: kept with what they show
        self._analysis_cells: tuple = (None, None, "")
        self._numbers = ",".join(["%.10g"] * (4 + 2 * mode_count))

    def __call__(self, monitor: Monitor, now_ns: int, cause: str, outcome: str, east, north,
                 update) -> None:
        try:
            e, n = float(east), float(north)
        except (TypeError, ValueError):
            e = n = float("nan")
        viv = update.viv if update is not None else None
        triggers = viv.triggers if viv is not None else ()
        self.write(_ROW % (
            now_ns / _NS, _utc_text(now_ns), cause, outcome,
            e, n, math.hypot(e, n), math.degrees(math.atan2(n, e)),
            self._analysis(monitor),
            "warning" if monitor.viv_active else "clear",
            (viv.event or "") if viv is not None else "",
            ";".join(f"{t.source}:{t.direction}:{t.mode_family}:{t.nearest_mode}"
                     for t in triggers),
            monitor.level(now_ns)))
        self.rows += 1

    def _analysis(self, monitor: Monitor) -> str:
        """The analysis columns of a row, comma-joined."""
        analysis, stamp_ns = monitor.analysis, monitor.analysis_stamp_ns
        cached = self._analysis_cells
        if cached[0] is analysis and cached[1] == stamp_ns:
            return cached[2]
        count = self.mode_count
        if analysis is None:
            cells = "," * (4 + 2 * count)
        else:
            eq = analysis.equilibrium
            in_plane = _fitted(analysis.in_plane_hz, count)
            out_of_plane = _fitted(analysis.out_of_plane_hz, count)
            numbers = [float(eq.tension_at_buoy), float(eq.tension_at_anchor),
                       math.degrees(eq.angle_at_buoy), math.degrees(eq.angle_at_anchor),
                       *in_plane, *out_of_plane]
            if len(in_plane) == len(out_of_plane) == count:
                cells = f"{stamp_ns / _NS:.9f}," + self._numbers % tuple(numbers)
            else:   # another mode count: empty cells where it has no mode
                cells = ",".join([f"{stamp_ns / _NS:.9f}", *map(_g, numbers[:4]),
                                  *_cells(in_plane, count), *_cells(out_of_plane, count)])
        self._analysis_cells = (analysis, stamp_ns, cells)
        return cells


_ROW_END = "\r\n"
_ROW = "%.9f,%s,%s,%s,%.10g,%.10g,%.10g,%.10g,%s,%s,%s,%s,%d" + _ROW_END


def _fitted(frequencies, count: int) -> list[float]:
    """The first ``count`` frequencies (fewer if there are fewer)."""
    return np.asarray(frequencies, dtype=float)[:count].tolist()


def _cells(numbers: list[float], count: int) -> list[str]:
    return list(map(_g, numbers)) + [""] * (count - len(numbers))


class _Progress:
    """A one-line progress bar on stderr, only when stderr is a terminal."""

    def __init__(self, total: int, enabled: bool | None = None, stream=None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = (self.stream.isatty() if enabled is None else enabled) and total > 0
        self.total = total
        self.started = time.monotonic()
        self.shown = 0.0

    def update(self, done: int, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self.shown < 0.2:
            return
        self.shown = now
        fraction = min(1.0, done / self.total)
        elapsed = now - self.started
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else float("nan")
        width = 30
        bar = "#" * int(width * fraction) + "." * (width - int(width * fraction))
        eta_text = f"{eta:6.0f} s left" if math.isfinite(eta) else "     ? s left"
        self.stream.write(f"\rreplay [{bar}] {100 * fraction:5.1f}% {done}/{self.total} "
                          f"{rate:7.0f} msg/s {eta_text}")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def _storage_of(path: Path) -> str:
    if path.is_file():
        return "mcap" if path.suffix == ".mcap" else "sqlite3"
    try:
        from ruamel.yaml import YAML
        meta = YAML(typ="safe").load((path / "metadata.yaml").read_text())
        storage = meta["rosbag2_bagfile_information"]["storage_identifier"]
        return storage if storage in STORAGE_FORMATS else "sqlite3"
    except Exception:
        return "sqlite3"


CHUNK_MESSAGES = 1024
"""Input messages read, analysed in one batch and written per step (bounded memory)."""


def _chunks(iterable, size: int):
    chunk = []
    for item in iterable:
        chunk.append(item)
        if len(chunk) == size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def _current_runs(chunk, current_topic: str):
    """``(start, stop)``: runs of current messages, each ended by a parameters message or the
    chunk's end (``stop`` is that message's index)."""
    start = 0
    for index, bag_msg in enumerate(chunk):
        if bag_msg.topic != current_topic:
            yield start, index
            start = index + 1
    if start < len(chunk):
        yield start, len(chunk)


@contextlib.contextmanager
def _collection_per_chunk():
    """Python's cyclic garbage collector once per chunk instead of automatically.

    A chunk allocates hundreds of thousands of objects (analyses, status text,
    CDR bytes) that live until it is written; automatic collections would scan
    them again and again (a fifth of the replay's time).  The objects that
    existed before the replay are frozen out of the scans meanwhile.
    """
    was_enabled = gc.isenabled()
    gc.freeze()
    gc.disable()
    try:
        yield gc.collect
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


def _decode_input(bag_msg, current_topic: str, path: Path):
    """(east, north, stamp_ns) of a current, the text of a buoy_parameters message."""
    if bag_msg.topic != current_topic:
        return bag_msg.decode(str(path)).data
    try:
        return messages.current_from_cdr(bag_msg.data)
    except ValueError as exc:
        raise BagError(f"corrupt message: cannot deserialize {bag_msg.msgtype}: {exc}",
                       path=path, topic=bag_msg.topic, offset=bag_msg.offset,
                       timestamp=bag_msg.timestamp) from None


def replay_bag(in_bag: str | os.PathLike, out_bag: str | os.PathLike | None,
               config: ReplayConfig | None = None, *, csv_path: str | os.PathLike | None = None,
               storage: str | None = None, progress: bool | None = None,
               overwrite: bool = False, copy_inputs: bool = True,
               compress: bool = False, build_workers: int = 1,
               on_progress: Callable[[int, int], None] | None = None) -> ReplayResult:
    """Replay ``in_bag`` into ``out_bag`` (and/or ``csv_path``); see the module doc.

    ``out_bag=None`` makes the node's decisions without building its
    messages (with ``csv_path``, or for benchmarks); ``result.outputs`` still
    counts what it would have written.  ``config.topics`` chooses the outputs written
    (default: all the node publishes).  ``on_progress(done, total)`` is called after
    every chunk of messages (the archive replay reports it across workers); ``progress``
    is the terminal progress bar.  ``build_workers`` processes build the fast path's tables
    (:func:`table_builders`: the same tables, sooner on several cores; 1, the default, builds
    them in this process).  Raises BagError (one line) for an unreadable, corrupt,
    truncated, empty or wrong-typed bag or an invalid configuration; no
    output exists afterwards in that case.
    """
    in_bag = Path(in_bag)
    check_outputs([in_bag], [out_bag, csv_path])
    config = config or ReplayConfig()
    cur_topic = fq_topic(config.current_topic)
    par_topic = fq_topic(config.parameters_topic)
    result = ReplayResult()
    started = time.monotonic()
    with BagReader(in_bag, {cur_topic: CURRENT_TYPE, par_topic: PARAMS_TYPE}) as reader:
        topics = reader.topics
        if cur_topic not in topics:
            raise BagError(f"no {cur_topic} topic in the bag (topics: "
                           f"{', '.join(sorted(topics)) or 'none'})", path=in_bag)
        inputs = [t for t in (cur_topic, par_topic) if t in topics]
        if reader.message_count([cur_topic]) == 0:
            raise BagError(f"the bag has no messages on {cur_topic}", path=in_bag)
        total = reader.message_count(inputs)
        storage = storage or _storage_of(in_bag)
        progress_bar = _Progress(total, progress)
        in_counts = {t: 0 for t in inputs}
        n = 0
        with contextlib.ExitStack() as stack:
            stack.callback(progress_bar.close)
            blas_threads = config.options.get("blas_threads", DEFAULT_BLAS_THREADS)
            stack.enter_context(limit_blas_threads(blas_threads))
            workers = stack.enter_context(table_builders(build_workers, blas_threads))
            collect_garbage = stack.enter_context(_collection_per_chunk())
            writer = None
            if out_bag is not None:
                writer = stack.enter_context(BagWriter(out_bag, storage, overwrite=overwrite,
                                                     compress=compress))
                for topic, msgtype in output_topics(config.node_name, config.namespace,
                                                    config.topics).items():
                    writer.add_topic(topic, msgtype, qos_latched())
                if copy_inputs:
                    for topic in inputs:
                        writer.add_topic(topic, topics[topic], reader.offered_qos(topic))

            replayer = Replayer(config, publish=writer is not None, workers=workers)
            # pieces built are kept even if the replay fails: they stay right
            stack.callback(replayer.analyze.keep)
            if csv_path is not None:
                tmp_csv = stack.enter_context(atomic_path(csv_path, overwrite=overwrite))
                csv_file = stack.enter_context(open(tmp_csv, "w", newline="", encoding="utf-8"))
                replayer.row = _CsvSink(csv_file, replayer.monitor.settings.mode_count)
            copy = writer is not None and copy_inputs
            for chunk in _chunks(reader.messages(inputs), CHUNK_MESSAGES):
                values = [_decode_input(m, cur_topic, in_bag) for m in chunk]
                for start, stop in _current_runs(chunk, cur_topic):
                    # currents up to the next buoy_parameters message share its parameters
                    replayer.prepare([v[:2] for v in values[start:stop]])
                    for index in range(start, min(stop + 1, len(chunk))):
                        bag_msg = chunk[index]
                        if copy:
                            replayer.copy_input(bag_msg.topic, bag_msg.timestamp, bag_msg.data)
                        if index < stop:
                            replayer.on_current(*values[index], bag_msg.timestamp)
                        else:  # the buoy_parameters message that ends the run
                            replayer.on_parameters(values[index], bag_msg.timestamp)
                for bag_msg in chunk:
                    in_counts[bag_msg.topic] += 1
                if writer is not None:
                    writer.write_many(replayer.drain())
                if result.first_stamp_ns is None:
                    result.first_stamp_ns = chunk[0].timestamp
                result.last_stamp_ns = chunk[-1].timestamp
                n += len(chunk)
                collect_garbage()
                progress_bar.update(n)
                if on_progress is not None:
                    on_progress(n, total)
            progress_bar.update(n, force=True)
        # every context above closed without error: bag and CSV are in place
        result.out_bag = None if out_bag is None else str(out_bag)
        result.csv = None if csv_path is None else str(csv_path)
    result.inputs = in_counts
    result.outcomes = dict(replayer.outcomes)
    result.outputs = {topic: count for topic, count in replayer.published.items() if count}
    result.monitor_counts = dict(replayer.monitor.counts)
    result.table_store_problems = replayer.analyze.store_problems
    result.messages_read = n
    result.seconds = time.monotonic() - started
    return result
