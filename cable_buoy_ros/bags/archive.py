"""Re-analyse an archive of recorded bags on a Dask cluster (``cable-buoy replay-archive``).

One bag is one task: a bag is a sequence in time and the node's state carries
through it, so a task calls :func:`cable_buoy_ros.bags.replay.replay_bag` on
the whole bag (``out_bag=None``, CSV only), exactly as ``cable-buoy replay BAG
--csv FILE --params FILE`` does.  The tasks run on a ``distributed.LocalCluster``
of N single-threaded worker processes, or on an existing cluster given by its
scheduler address (the workers must then see the bags and the output folder
at the same paths: a shared file system).

Per bag, in the output folder:

* ``<name>.csv`` -- byte for byte the CSV of ``cable-buoy replay``; or
  ``<name>.parquet`` (``fmt="parquet"``): the same columns and values, the
  numeric columns as float64 (empty cells as nulls, ``nan`` as NaN), the text
  columns as strings;
* ``<name>.<fmt>.done`` -- the completion record (JSON): what the table was
  made from (SHA-256 of the params file's content, size and mtime of every
  file of the bag, table format, package version) and the table's size and
  mtime, plus the bag's summary row.  A bag is *up to date*, and skipped on a
  re-run, when its record exists, matches all of those, and the table on disk
  still has the recorded size and mtime.  Tables and records are written
  atomically (temporary file, rename), table first, so an interrupted run
  never leaves a record without its table nor a half-written table.

``<name>`` is the bag's file or directory name (``.mcap``/``.db3`` stripped);
bags with equal names in different folders get as many parent folder names
as it takes to tell them apart (``2024__m1__rec``).

With a table store (``table_store=``, ``--table-store DIR``, or the params file's
``table_store``; a directory every worker sees) the fast path's tables are kept there, one
file per parameter set (:class:`cable_buoy_ros.monitor.table_store.TableStore`): a
parameter set shared by many bags, or met again on a re-run, is built once, not once per
bag.  A bag's numbers then depend on the pieces already kept (the table's answer or the
direct computation's, equal within 1e-9): the last printed digit may differ from a
replay without the store.  A file of the store a worker cannot read (damaged) or write is
rebuilt or left unkept, never a failed bag: :attr:`ArchiveResult.table_store_problems`
(``cable-buoy replay-archive`` prints them as warnings).

``summary.csv`` has one row per bag (in the order given): its path, status
(``ok``/``error``), error text, time span, messages, analyses, hours under VIV
warning, maximum tensions, the range of the lowest in-plane and out-of-plane
frequencies (see :data:`SUMMARY_COLUMNS`, :func:`table_summary`).

Dask and pyarrow are the optional ``archive`` extra; they are imported only
when an archive run starts.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import logging
import math
import os
import shutil
import sys
import tempfile
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

from cable_buoy_ros.bags.bag_io import BagError, atomic_path

__all__ = ["ArchiveError", "ArchiveResult", "FORMATS", "SUMMARY_COLUMNS", "run_archive",
           "table_names", "table_summary", "csv_to_parquet", "require_extra", "default_workers"]

FORMATS = ("csv", "parquet")
RECORD_VERSION = 1
EXTRA_HINT = "pip install 'cable_buoy_ros[archive]' (or pip install -r requirements.txt)"
#: CSV columns that hold text; every other column of the replay CSV is a number.
STRING_COLUMNS = frozenset({"time_utc", "cause", "outcome", "viv_state", "viv_event",
                            "viv_triggers"})

SUMMARY_NAME = "summary"
"""The summary's file stem in ``--out``: no bag's table takes it (``summary~2.csv``)."""

SUMMARY_COLUMNS = (
    "bag", "table", "status", "error", "first_time", "last_time", "first_time_utc",
    "last_time_utc", "hours", "messages", "rows", "analyses", "viv_warning_hours",
    "max_tension_buoy", "max_tension_anchor", "min_in_plane_hz_1", "max_in_plane_hz_1",
    "min_out_of_plane_hz_1", "max_out_of_plane_hz_1", "replayed", "seconds",
)
_NS = 1_000_000_000


class ArchiveError(BagError):
    """An archive run cannot start (missing extra, bad arguments, no scheduler)."""


def require_extra() -> None:
    """Raise ArchiveError (one line) unless dask.distributed and pyarrow can be imported."""
    missing = []
    for module in ("distributed", "pyarrow"):
        try:
            __import__(module)
        except ImportError:
            missing.append("dask[distributed]" if module == "distributed" else module)
    if missing:
        raise ArchiveError(f"{' and '.join(missing)} not installed (the archive extra): "
                           f"{EXTRA_HINT}")


def default_workers() -> int:
    """The machine's cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


# ------------------------------------------------------------------------- naming
def _bag_stem(path: Path) -> str:
    name = path.name
    if path.suffix in (".mcap", ".db3") and not path.is_dir():
        name = path.stem
    return name or "bag"


def table_names(bags: Sequence[Path]) -> list[str]:
    """A table name per (resolved, distinct) bag path: its name, with as many parent folder
    names (joined by ``__``) as it takes to make equal names unique."""
    parts = [list(p.parent.parts[1:] if p.is_absolute() else p.parent.parts) + [_bag_stem(p)]
             for p in bags]
    depth = [1] * len(bags)
    while True:
        names = ["__".join(q[-d:]) for q, d in zip(parts, depth)]
        groups: dict[str, list[int]] = {}
        for index, name in enumerate(names):
            groups.setdefault(name, []).append(index)
        clashes = [i for g in groups.values() if len(g) > 1 for i in g]
        grown = False
        for i in clashes:
            if depth[i] < len(parts[i]):
                depth[i] += 1
                grown = True
        if not clashes or not grown:
            break
    # still equal (cannot happen for distinct resolved paths, but never overwrite a table),
    # or a bag named like the summary (its table was summary.csv, overwritten by it)
    seen: dict[str, int] = {SUMMARY_NAME: 1}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}~{seen[name]}")
    return out


# -------------------------------------------------------------------- idempotence
def _bag_signature(bag: Path) -> list[list]:
    """[name, size, mtime_ns] of the bag's file, or of every file in the bag directory."""
    if bag.is_dir():
        files = sorted(p for p in bag.iterdir() if p.is_file())
        if not files:
            raise BagError("empty bag directory", path=bag)
    elif bag.is_file():
        files = [bag]
    else:
        raise BagError("no such bag (file or directory)", path=bag)
    out = []
    for p in files:
        st = p.stat()
        out.append([p.name, st.st_size, st.st_mtime_ns])
    return out


def _package_version() -> str:
    try:
        from cable_buoy_ros import __version__
        return str(__version__)
    except ImportError:  # pragma: no cover
        return "unknown"


def _record_path(table: Path) -> Path:
    return table.with_name(table.name + ".done")


def _up_to_date(job: dict) -> dict | None:
    """The summary row stored in the job's completion record, if the table is complete and
    made from the same bag, params and format; else None."""
    table = Path(job["table"])
    try:
        record = json.loads(_record_path(table).read_text(encoding="utf-8"))
        st = table.stat()
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("record_version") != RECORD_VERSION:
        return None
    if record.get("key") != job["key"]:
        return None
    if [record.get("table_size"), record.get("table_mtime_ns")] != [st.st_size, st.st_mtime_ns]:
        return None
    row = record.get("summary")
    return dict(row) if isinstance(row, dict) else None


def _write_record(job: dict, row: dict) -> None:
    table = Path(job["table"])
    st = table.stat()
    record = {"record_version": RECORD_VERSION, "key": job["key"], "bag": job["bag"],
              "table": table.name, "table_size": st.st_size, "table_mtime_ns": st.st_mtime_ns,
              "summary": row}
    with atomic_path(_record_path(table)) as tmp:
        tmp.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n", encoding="utf-8")


def _remove_partials(jobs: Iterable[dict]) -> None:
    """Temporary files of these jobs' tables and records left by a killed worker."""
    for job in jobs:
        table = Path(job["table"])
        record = _record_path(table)
        patterns = [f".{table.stem}.*.partial{table.suffix}",
                    f".{record.stem}.*.partial{record.suffix}",
                    f".{job['name']}.{job['fmt']}.partial-*"]
        for pattern in patterns:
            for path in table.parent.glob(pattern):
                with contextlib.suppress(OSError):
                    if path.is_dir():
                        shutil.rmtree(path)
                    else:
                        path.unlink()


# ------------------------------------------------------------------ the table summary
def _ns(text: str) -> int:
    """``'1717200000.123456789'`` -> ns, exactly."""
    sign = -1 if text.startswith("-") else 1
    whole, _, frac = text.lstrip("+-").partition(".")
    return sign * (int(whole or 0) * _NS + int((frac + "000000000")[:9]))


def _utc_text(now_ns: int) -> str:
    """ISO 8601 UTC with milliseconds, as the replay CSV's ``time_utc``."""
    from datetime import datetime, timezone
    return (datetime.fromtimestamp(now_ns // _NS, tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
            + f".{now_ns % _NS // 1_000_000:03d}Z")


class _Extreme:
    """Min and max of a column's non-empty numeric cells, keeping the cells' text."""

    def __init__(self) -> None:
        self.low: tuple[float, str] | None = None
        self.high: tuple[float, str] | None = None

    def add(self, text: str) -> None:
        if not text:
            return
        value = float(text)
        if math.isnan(value):
            return
        if self.low is None or value < self.low[0]:
            self.low = (value, text)
        if self.high is None or value > self.high[0]:
            self.high = (value, text)


def table_summary(csv_path: str | os.PathLike) -> dict[str, str]:
    """The summary numbers of one replay CSV (text, as the summary writes them).

    ``first_time``/``last_time``: the first and last row's ``time`` (as in the CSV),
    ``hours`` their difference; ``rows``: the CSV's rows; ``analyses``: rows whose
    ``outcome`` is ``ok`` (an analysis published); ``viv_warning_hours``: the time during
    which ``viv_state`` is ``warning`` -- a row's state holds from its time to the next
    row's; ``max_tension_*``: the largest ``tension_buoy``/``tension_anchor``;
    ``min/max_*_hz_1``: the range of ``in_plane_hz_1`` and ``out_of_plane_hz_1``.
    Cells are copied from the CSV, so they compare equal as text.
    """
    with open(csv_path, newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if header is None:
            raise BagError("empty replay table", path=csv_path)
        col = {name: k for k, name in enumerate(header)}
        i_time, i_outcome, i_viv = col["time"], col["outcome"], col["viv_state"]
        extremes = {name: _Extreme() for name in ("tension_buoy", "tension_anchor",
                                                  "in_plane_hz_1", "out_of_plane_hz_1")}
        indices = [(col[name], ext) for name, ext in extremes.items() if name in col]
        rows = analyses = 0
        warning_ns = 0
        first = last = None
        previous_ns = None
        previous_warning = False
        for row in reader:
            rows += 1
            text = row[i_time]
            now = _ns(text)
            if first is None:
                first = text
            last = text
            if previous_warning:
                warning_ns += now - previous_ns
            previous_ns, previous_warning = now, row[i_viv] == "warning"
            if row[i_outcome] == "ok":
                analyses += 1
            for index, ext in indices:
                ext.add(row[index])

    def text_of(value):
        return "" if value is None else value[1]

    out = {"rows": str(rows), "analyses": str(analyses),
           "first_time": first or "", "last_time": last or "",
           "first_time_utc": _utc_text(_ns(first)) if first else "",
           "last_time_utc": _utc_text(_ns(last)) if last else "",
           "hours": "%.9g" % ((_ns(last) - _ns(first)) / 3.6e12) if first else "",
           "viv_warning_hours": "%.9g" % (warning_ns / 3.6e12),
           "max_tension_buoy": text_of(extremes["tension_buoy"].high),
           "max_tension_anchor": text_of(extremes["tension_anchor"].high),
           "min_in_plane_hz_1": text_of(extremes["in_plane_hz_1"].low),
           "max_in_plane_hz_1": text_of(extremes["in_plane_hz_1"].high),
           "min_out_of_plane_hz_1": text_of(extremes["out_of_plane_hz_1"].low),
           "max_out_of_plane_hz_1": text_of(extremes["out_of_plane_hz_1"].high)}
    return out


# --------------------------------------------------------------------------- parquet
def csv_to_parquet(csv_path: str | os.PathLike, parquet_path: str | os.PathLike) -> None:
    """The replay CSV as a Parquet file (atomically; streamed in blocks, bounded memory).

    Numeric columns become float64 (empty cells nulls, ``nan`` NaN), the text columns
    (:data:`STRING_COLUMNS`) strings (empty cells empty strings)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    with open(csv_path, newline="", encoding="utf-8") as handle:
        header = next(csv.reader(handle), [])
    types = {name: pa.string() if name in STRING_COLUMNS else pa.float64() for name in header}
    convert = pacsv.ConvertOptions(column_types=types, null_values=[""],
                                   strings_can_be_null=False,
                                   quoted_strings_can_be_null=False)
    with atomic_path(parquet_path) as tmp:
        reader = pacsv.open_csv(csv_path, read_options=pacsv.ReadOptions(block_size=1 << 22),
                                convert_options=convert)
        with pq.ParquetWriter(tmp, reader.schema) as writer:
            for batch in reader:
                writer.write_batch(batch)


# ------------------------------------------------------- per-message progress (worker)
def _message_reporter(topic: str | None, name: str):
    """A callback(done, total) that logs a Dask event at most once a second."""
    if topic is None:
        return None
    try:
        from distributed import get_worker
        worker = get_worker()
    except (ImportError, ValueError):
        return None
    last = [0.0]

    def report(done: int, total: int) -> None:
        now = time.monotonic()
        if now - last[0] >= 1.0 or done >= total:
            last[0] = now
            with contextlib.suppress(Exception):
                worker.log_event(topic, {"bag": name, "done": done, "total": total})
    return report


# ------------------------------------------------------------------------ the task
def _failure_row(job: dict, error: BaseException | str) -> dict:
    text = error if isinstance(error, str) else (" ".join(str(error).split())
                                                 or type(error).__name__)
    if job["bag"] not in text:
        text = f"{job['bag']}: {text}"
    return {"bag": job["bag"], "table": "", "status": "error", "error": text,
            "replayed": "no"}


def replay_one(job: dict, config, topic: str | None = None) -> dict:
    """The task: replay one bag into its table, write its completion record; return its
    summary row.  Never raises for a bad bag (the row says ``error``)."""
    from cable_buoy_ros.bags.replay import replay_bag

    started = time.monotonic()
    table = Path(job["table"])
    reporter = _message_reporter(topic, job["name"])
    try:
        with contextlib.ExitStack() as stack:
            if job["fmt"] == "csv":
                csv_path = table
            else:
                workdir = Path(tempfile.mkdtemp(prefix=f".{job['name']}.{job['fmt']}.partial-",
                                                dir=table.parent))
                stack.callback(shutil.rmtree, workdir, True)
                csv_path = workdir / "table.csv"
            # a re-run replaces the table of a bag that changed
            result = replay_bag(job["bag"], None, config, csv_path=csv_path, overwrite=True,
                                progress=False, on_progress=reporter)
            row = table_summary(csv_path)
            if job["fmt"] == "parquet":
                csv_to_parquet(csv_path, table)
        row.update({"bag": job["bag"], "table": table.name, "status": "ok", "error": "",
                    "messages": str(result.messages_read), "replayed": "yes",
                    "seconds": "%.3f" % (time.monotonic() - started)})
        _write_record(job, row)
        # not in the record: they concern the store, not the table
        row["table_store_problems"] = result.table_store_problems
        return row
    except Exception as exc:  # one bad bag never loses the others
        return _failure_row(job, exc)


# -------------------------------------------------------------------- progress display
class _Display:
    """One stderr line: bags and messages done across the workers."""

    def __init__(self, total_bags: int, enabled: bool, stream) -> None:
        self.total = total_bags
        self.enabled = enabled
        self.stream = stream
        self.lock = threading.Lock()
        self.started = time.monotonic()
        self.done = self.failed = self.skipped = 0
        self.finished_messages = 0
        self.running: dict[str, int] = {}
        self.over: set[str] = set()  # finished bags (a late progress event changes nothing)
        self.shown = 0.0
        self.width = 0

    def event(self, event) -> None:
        msg = event[1] if isinstance(event, (tuple, list)) and len(event) == 2 else event
        with contextlib.suppress(Exception):
            with self.lock:
                if msg["bag"] in self.over:
                    return
                self.running[msg["bag"]] = int(msg["done"])
            self.draw()

    def finished(self, name: str, row: dict) -> None:
        with self.lock:
            self.running.pop(name, None)
            self.over.add(name)
            self.done += 1
            if row["status"] != "ok":
                self.failed += 1
            elif row.get("replayed") != "yes":
                self.skipped += 1
            else:
                with contextlib.suppress(ValueError, KeyError):
                    self.finished_messages += int(row["messages"])
        self.draw(force=True)

    def draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        with self.lock:
            now = time.monotonic()
            if not force and now - self.shown < 0.2:
                return
            self.shown = now
            messages = self.finished_messages + sum(self.running.values())
            elapsed = now - self.started
            rate = messages / elapsed if elapsed > 0 else 0.0
            text = (f"replay-archive: bags {self.done}/{self.total} done "
                    f"({self.failed} failed, {self.skipped} up to date), "
                    f"messages {messages} replayed ({rate:.0f} msg/s), "
                    f"{len(self.running)} running")
            self.stream.write("\r" + text.ljust(self.width))
            self.width = len(text)
            self.stream.flush()

    def note(self, line: str) -> None:
        with self.lock:
            if self.enabled and self.width:
                self.stream.write("\r" + " " * self.width + "\r")
                self.width = 0
            self.stream.write(line + "\n")
            self.stream.flush()
        self.draw(force=True)

    def close(self) -> None:
        if self.enabled and self.width:
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------- the run
@dataclass
class ArchiveResult:
    rows: list[dict] = field(default_factory=list)   # per bag, in the order given
    summary: Path | None = None
    seconds: float = 0.0
    dashboard: str | None = None

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r["status"] != "ok"]

    @property
    def replayed(self) -> list[dict]:
        return [r for r in self.rows if r.get("replayed") == "yes"]

    @property
    def messages(self) -> int:
        return sum(int(r.get("messages") or 0) for r in self.rows if r["status"] == "ok")

    @property
    def table_store_problems(self) -> list[str]:
        """The table store's files the workers could not read or write (one line each,
        once each)."""
        return list(dict.fromkeys(problem for row in self.rows
                                  for problem in row.get("table_store_problems", ())))


def _jobs(bags: Sequence[str | os.PathLike], out_dir: Path, fmt: str, params_sha: str) -> list:
    paths, seen = [], set()
    for bag in bags:
        path = Path(os.path.abspath(os.fspath(bag)))
        key = os.path.realpath(path)
        if key not in seen:
            seen.add(key)
            paths.append(path)
    jobs = []
    for path, name in zip(paths, table_names(paths)):
        job = {"bag": str(path), "name": name, "fmt": fmt,
               "table": str(out_dir / f"{name}.{fmt}"), "key": None, "error": None}
        try:
            job["key"] = {"params_sha256": params_sha, "bag_files": _bag_signature(path),
                          "table_format": fmt, "cable_buoy_ros": _package_version()}
        except (BagError, OSError) as exc:
            job["error"] = exc
        jobs.append(job)
    return jobs


def _write_summary(path: Path, rows: list[dict]) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, SUMMARY_COLUMNS, restval="", extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)


@contextlib.contextmanager
def _connect(scheduler: str | None, workers: int | None, dashboard_address: str | None):
    """(client, cluster or None): a LocalCluster of ``workers`` single-threaded processes,
    or the cluster of the scheduler at ``scheduler``."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ArchiveError(f"cannot connect to the Dask scheduler at {scheduler}: "
                               f"{' '.join(str(exc).split())}") from None
        with client:
            yield client, None
        return
    cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1,
                           processes=True, dashboard_address=dashboard_address,
                           silence_logs=logging.ERROR, preload=[__name__])
    try:
        with Client(cluster) as client:
            yield client, cluster
    finally:
        cluster.close()


def run_archive(bags: Sequence[str | os.PathLike], out_dir: str | os.PathLike, *,
                params: str | os.PathLike | None, fmt: str = "csv", workers: int | None = None,
                scheduler: str | None = None, client=None, progress: bool | None = None,
                stream=None, error_prefix: str | None = None, warning_prefix: str | None = None,
                dashboard_address: str | None = ":0", config_overrides: dict | None = None,
                table_store: str | os.PathLike | None = None) -> ArchiveResult:
    """Replay every bag into ``out_dir`` on Dask; see the module doc.

    ``client``: an existing ``distributed.Client`` to use (else a LocalCluster of
    ``workers`` processes is started, or ``scheduler`` is connected to).  ``progress``:
    the stderr progress line (default: when ``stream`` is a terminal).  With
    ``error_prefix``, every failed bag is printed on ``stream`` as one line as it fails;
    with ``warning_prefix``, every file of the table store a worker could not read or write
    (:attr:`ArchiveResult.table_store_problems`), once.
    Bad bags do not raise: they are rows with ``status`` ``error``.  Ctrl-C
    (KeyboardInterrupt) cancels the tasks, shuts a LocalCluster down, removes the
    temporary files of unfinished tables and propagates.  ``table_store``: the directory of
    the kept speed tables (default: the params file's ``table_store``; none if empty).
    """
    require_extra()
    from cable_buoy_ros.bags.replay import config_from_params_file

    stream = stream or sys.stderr
    if fmt not in FORMATS:
        raise ArchiveError(f"unknown table format {fmt!r} (one of {', '.join(FORMATS)})")
    if workers is not None and workers < 1:
        raise ArchiveError(f"--workers must be at least 1, not {workers}")
    if not bags:
        raise ArchiveError("no bags given")
    started = time.monotonic()
    config = config_from_params_file(params, **(config_overrides or {}))
    params_sha = hashlib.sha256(Path(params).read_bytes()).hexdigest() if params else "defaults"
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if table_store is not None:
        config.options["table_store"] = str(table_store)
    if config.options.get("table_store"):       # the workers' working directory may differ
        config.options["table_store"] = os.path.abspath(
            os.path.expanduser(config.options["table_store"]))
    jobs = _jobs(bags, out_dir, fmt, params_sha)
    result = ArchiveResult()
    rows: dict[int, dict] = {}
    display = _Display(len(jobs), stream.isatty() if progress is None else progress, stream)
    warned: set[str] = set()     # store problems shown (workers may meet the same file)

    def finish(index: int, row: dict) -> None:
        rows[index] = row
        display.finished(jobs[index]["name"], row)
        if row["status"] != "ok" and error_prefix is not None:
            display.note(f"{error_prefix}{row['error']}")
        for problem in row.get("table_store_problems", ()):
            if warning_prefix is not None and problem not in warned:
                display.note(f"{warning_prefix}{problem}")
            warned.add(problem)

    pending = []
    for index, job in enumerate(jobs):
        if job["error"] is not None:
            finish(index, _failure_row(job, job["error"]))
            continue
        row = _up_to_date(job)
        if row is not None:
            row.update(bag=job["bag"], replayed="no")
            finish(index, row)
        else:
            pending.append(index)
    _remove_partials(jobs[i] for i in pending)

    if pending:
        with contextlib.ExitStack() as stack:
            cluster = None  # a LocalCluster of ours: its workers are gone after shutdown
            if client is None:
                client, cluster = stack.enter_context(
                    _connect(scheduler, workers, dashboard_address))
                if cluster is not None and dashboard_address is not None:
                    result.dashboard = client.dashboard_link
                    display.note(f"replay-archive: Dask dashboard at {client.dashboard_link}"
                                 + ("" if _has_bokeh() else " (pip install bokeh to view it)"))
            topic = None
            if display.enabled:
                topic = f"cable-buoy-archive-{uuid.uuid4().hex}"
                client.subscribe_topic(topic, display.event)
                stack.callback(_quietly, client.unsubscribe_topic, topic)
            run_id = uuid.uuid4().hex[:8]
            display.started = time.monotonic()  # the rate counts replay time, not start-up
            futures = {}
            for index in pending:
                job = dict(jobs[index], error=None)
                future = client.submit(replay_one, job, config, topic, pure=False,
                                       key=f"replay-bag-{run_id}-{index}")
                futures[future] = index
            try:
                from distributed import as_completed
                for future in as_completed(list(futures)):
                    index = futures[future]
                    try:
                        row = future.result()
                    except Exception as exc:  # the worker died (KilledWorker), ...
                        row = _failure_row(jobs[index], exc)
                    finish(index, row)
            except BaseException:
                _quietly(client.cancel, list(futures))
                if cluster is not None:
                    _kill_workers(cluster)
                stack.close()  # shut the cluster down before cleaning up after its workers
                if cluster is not None:
                    _remove_partials(jobs[i] for i in pending if i not in rows)
                display.close()
                raise
    display.close()
    result.rows = [rows[i] for i in range(len(jobs))]
    result.summary = out_dir / f"{SUMMARY_NAME}.csv"
    _write_summary(result.summary, result.rows)
    result.seconds = time.monotonic() - started
    return result


def dask_setup(worker) -> None:
    """Worker preload of our LocalCluster: Ctrl-C reaches the whole process group, and only
    the client handles it (it shuts the cluster down); workers would print tracebacks."""
    import signal
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _kill_workers(cluster) -> None:
    """Stop our LocalCluster's worker processes now (a task cannot be interrupted, and a
    graceful close would wait seconds for it); their temporary files are removed after."""
    import signal
    nannies = list(getattr(cluster, "workers", {}).values())
    for nanny in nannies:
        _quietly(nanny.close_gracefully)  # no restart of the killed worker
    for nanny in nannies:
        pid = getattr(nanny, "pid", None)
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def _quietly(func, *args) -> None:
    with contextlib.suppress(Exception):
        func(*args)


def _has_bokeh() -> bool:
    import importlib.util
    return importlib.util.find_spec("bokeh") is not None
