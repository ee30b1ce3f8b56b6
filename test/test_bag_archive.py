"""``cable-buoy replay-archive``: many bags on Dask, one table per bag, summary, resumption.

Short sample records and the taut model keep it fast; a LocalCluster with worker processes
is started by the CLI in two tests only, the others use one in-process cluster (threads,
tcp) that the CLI reaches with ``--scheduler``.
"""

from __future__ import annotations

import csv
import io
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import distributed  # the archive extra, installed by the README's commands
from bag_helpers import REPO, TAUT_PARAMS, cli_command, parse_cli, run_cli
from cable_buoy_ros.bags.replay import config_from_params_file, replay_bag
from cable_buoy_ros.bags.sample_bag import write_sample_bag
from cable_buoy_ros.bags.sample_record import SampleRecordConfig

from cable_buoy_ros.bags import archive

ERROR = "cable-buoy replay-archive: error: "


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """Three short records (two of them named ``rec`` in different folders, both storages),
    the taut params file and each bag's single replay CSV (the reference)."""
    root = tmp_path_factory.mktemp("archive")
    params = Path(shutil.copy(TAUT_PARAMS, root / "taut.yaml"))
    bags = {"a": root / "a" / "rec", "b": root / "b" / "rec", "c": root / "c.mcap.d"}
    write_sample_bag(bags["a"], SampleRecordConfig(hours=1 / 6), storage="sqlite3")
    write_sample_bag(bags["b"], SampleRecordConfig(hours=0.2, seed=3), storage="mcap")
    write_sample_bag(bags["c"], SampleRecordConfig(hours=0.25, seed=5), storage="mcap")
    config = config_from_params_file(params)
    refs, counts = {}, {}
    for key, bag in bags.items():
        refs[key] = root / f"ref_{key}.csv"
        counts[key] = replay_bag(bag, None, config, csv_path=refs[key]).messages_read
    return {"root": root, "params": params, "bags": bags, "refs": refs, "counts": counts}


@pytest.fixture(scope="module")
def cluster():
    """An in-process cluster (two single-threaded workers) reachable over tcp."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        yield cl.scheduler_address, client


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _by_hand(csv_path: Path) -> dict:
    """The summary's numbers recomputed from the replay CSV, independently."""
    rows = _rows(csv_path)
    t = [float(r["time"]) for r in rows]
    warning = sum(t[k + 1] - t[k] for k in range(len(rows) - 1)
                  if rows[k]["viv_state"] == "warning")

    def numbers(name):
        return [float(r[name]) for r in rows if r[name] != ""]
    return {"first_time": float(rows[0]["time"]), "last_time": float(rows[-1]["time"]),
            "hours": (t[-1] - t[0]) / 3600, "rows": len(rows),
            "analyses": sum(r["outcome"] == "ok" for r in rows),
            "viv_warning_hours": warning / 3600,
            "max_tension_buoy": max(numbers("tension_buoy")),
            "max_tension_anchor": max(numbers("tension_anchor")),
            "min_in_plane_hz_1": min(numbers("in_plane_hz_1")),
            "max_in_plane_hz_1": max(numbers("in_plane_hz_1")),
            "min_out_of_plane_hz_1": min(numbers("out_of_plane_hz_1")),
            "max_out_of_plane_hz_1": max(numbers("out_of_plane_hz_1"))}


def _check_summary_row(row: dict, ref_csv: Path, messages: int) -> None:
    assert row["status"] == "ok" and row["error"] == ""
    assert int(row["messages"]) == messages
    expected = _by_hand(ref_csv)
    rows = _rows(ref_csv)
    assert (row["first_time_utc"], row["last_time_utc"]) == \
        (rows[0]["time_utc"], rows[-1]["time_utc"])
    assert expected["viv_warning_hours"] > 0  # the record has VIV warnings to count
    for name, value in expected.items():
        assert math.isclose(float(row[name]), value, rel_tol=1e-8, abs_tol=1e-9), name


def _mtimes(directory: Path) -> dict:
    return {p.name: p.stat().st_mtime_ns for p in directory.iterdir()}


def test_archive_equals_single_replays_and_reruns_skip(setup, tmp_path):
    """--workers 2 (a LocalCluster of processes): every table is the single replay's CSV byte
    for byte, the summary's numbers are those of the CSV; a re-run replays nothing."""
    out = tmp_path / "out"
    bags = setup["bags"]
    result = run_cli("replay-archive", bags["a"], bags["b"], bags["c"], "--params",
                     setup["params"], "--out", out, "--workers", "2", timeout=240)
    assert result.returncode == 0, result.stderr
    assert "Dask dashboard at http" in result.stderr
    assert "3 replayed, 0 up to date, 0 failed" in result.stdout
    names = {"a": "a__rec", "b": "b__rec", "c": "c.mcap.d"}  # equal names told apart
    for key, name in names.items():
        assert (out / f"{name}.csv").read_bytes() == setup["refs"][key].read_bytes(), key
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{n}.csv" for n in names.values()] + [f"{n}.csv.done" for n in names.values()]
        + ["summary.csv"])
    summary = _rows(out / "summary.csv")
    assert [r["bag"] for r in summary] == [str(bags[k]) for k in "abc"]
    for row, key in zip(summary, "abc"):
        assert row["table"] == f"{names[key]}.csv" and row["replayed"] == "yes"
        _check_summary_row(row, setup["refs"][key], setup["counts"][key])

    before = _mtimes(out)
    again = run_cli("replay-archive", bags["a"], bags["b"], bags["c"], "--params",
                    setup["params"], "--out", out, "--workers", "2")
    assert again.returncode == 0, again.stderr
    assert "0 replayed, 3 up to date" in again.stdout
    assert "dashboard" not in again.stderr  # nothing to do: no cluster started
    after = _mtimes(out)
    assert {k: v for k, v in after.items() if k != "summary.csv"} == \
        {k: v for k, v in before.items() if k != "summary.csv"}
    rerun = _rows(out / "summary.csv")
    assert [r["replayed"] for r in rerun] == ["no"] * 3
    assert [{k: v for k, v in r.items() if k != "replayed"} for r in rerun] == \
        [{k: v for k, v in r.items() if k != "replayed"} for r in summary]


def test_parquet_has_the_csv_values(setup, cluster, tmp_path):
    _, client = cluster
    bags = setup["bags"]
    stream = io.StringIO()
    result = archive.run_archive([bags["a"], bags["c"]], tmp_path, params=setup["params"],
                                 fmt="parquet", client=client, progress=True, stream=stream)
    assert not result.failed
    assert "bags 2/2 done (0 failed, 0 up to date)" in stream.getvalue()
    import pyarrow.parquet as pq
    for key, name in (("a", "rec"), ("c", "c.mcap.d")):
        table = pq.read_table(tmp_path / f"{name}.parquet")
        ref = _rows(setup["refs"][key])
        assert table.column_names == list(ref[0])
        assert table.num_rows == len(ref)
        data = table.to_pydict()
        for column in table.column_names:
            field = table.schema.field(column)
            if column in archive.STRING_COLUMNS:
                assert str(field.type) == "string", column
                assert data[column] == [r[column] for r in ref], column
            else:
                assert str(field.type) == "double", column
                expected = [None if r[column] == "" else float(r[column]) for r in ref]
                got = data[column]
                assert len(got) == len(expected)
                for g, e in zip(got, expected):
                    assert (g is None and e is None) or g == e or \
                        (math.isnan(g) and math.isnan(e)), column
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "c.mcap.d.parquet", "c.mcap.d.parquet.done", "rec.parquet", "rec.parquet.done",
        "summary.csv"]
    for row, key in zip(_rows(tmp_path / "summary.csv"), "ac"):
        _check_summary_row(row, setup["refs"][key], setup["counts"][key])


def test_bad_bags_do_not_lose_the_others(setup, cluster, tmp_path):
    address, _ = cluster
    bags = setup["bags"]
    truncated = tmp_path / "bags" / "truncated"
    shutil.copytree(bags["a"], truncated)
    db3 = next(truncated.glob("*.db3"))
    db3.write_bytes(db3.read_bytes()[: db3.stat().st_size * 6 // 10])
    missing = tmp_path / "bags" / "missing"
    out = tmp_path / "out"
    result = run_cli("replay-archive", bags["a"], truncated, missing, bags["c"], "--params",
                     setup["params"], "--out", out, "--scheduler", address)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 2, result.stderr
    assert all(line.startswith(ERROR) for line in lines)
    assert any(str(truncated) in line and "truncated" in line for line in lines)
    assert any(str(missing) in line and "no such bag" in line for line in lines)
    assert "2 replayed, 0 up to date, 2 failed" in result.stdout
    assert (out / "rec.csv").read_bytes() == setup["refs"]["a"].read_bytes()
    assert (out / "c.mcap.d.csv").read_bytes() == setup["refs"]["c"].read_bytes()
    assert sorted(p.name for p in out.iterdir()) == [
        "c.mcap.d.csv", "c.mcap.d.csv.done", "rec.csv", "rec.csv.done", "summary.csv"]
    summary = {r["bag"]: r for r in _rows(out / "summary.csv")}
    assert [summary[str(p)]["status"] for p in (bags["a"], truncated, missing, bags["c"])] \
        == ["ok", "error", "error", "ok"]
    assert "truncated" in summary[str(truncated)]["error"]
    assert summary[str(missing)]["error"] in result.stderr
    _check_summary_row(summary[str(bags["c"])], setup["refs"]["c"], setup["counts"]["c"])


def test_resumed_run_skips_complete_tables_only(setup, cluster, tmp_path):
    """Interrupted = run on a subset; the full run then replays only the rest, and a table
    is redone when its bag, the params file's content or the table changed."""
    _, client = cluster
    bags, params = setup["bags"], setup["params"]
    calls = []

    def run(*keys, params_file=params):
        result = archive.run_archive([bags[k] for k in keys], tmp_path / "out",
                                     params=params_file, client=client)
        assert not result.failed
        calls.append([r["replayed"] for r in result.rows])
        return result

    run("a")
    first = _mtimes(tmp_path / "out")
    run("a", "c")
    assert calls[-1] == ["no", "yes"]
    assert {k: v for k, v in _mtimes(tmp_path / "out").items() if k.startswith("rec.")} == \
        {k: v for k, v in first.items() if k.startswith("rec.")}
    assert (tmp_path / "out" / "rec.csv").read_bytes() == setup["refs"]["a"].read_bytes()
    assert (tmp_path / "out" / "c.mcap.d.csv").read_bytes() == setup["refs"]["c"].read_bytes()
    run("a", "c")
    assert calls[-1] == ["no", "no"]
    # a table damaged or replaced after its record: redone
    with open(tmp_path / "out" / "rec.csv", "a") as handle:
        handle.write("x\n")
    run("a", "c")
    assert calls[-1] == ["yes", "no"]
    assert (tmp_path / "out" / "rec.csv").read_bytes() == setup["refs"]["a"].read_bytes()
    # same params values, other file content: redone (the content hash decides)
    other = tmp_path / "taut_commented.yaml"
    other.write_text(params.read_text() + "# a comment\n")
    run("a", "c", params_file=other)
    assert calls[-1] == ["yes", "yes"]
    # the bag touched
    bag_file = next(bags["c"].glob("*.mcap"))
    stat = bag_file.stat()
    try:
        os.utime(bag_file, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
        run("a", "c", params_file=other)
        assert calls[-1] == ["no", "yes"]
    finally:
        os.utime(bag_file, ns=(stat.st_atime_ns, stat.st_mtime_ns))


def test_ctrl_c_leaves_complete_tables_only_and_resumes(setup, cluster, tmp_path):
    """Ctrl-C (SIGINT to the process group) after the first table: exit 130, no traceback,
    no half-written table; the re-run skips the finished bag and completes the other."""
    address, _ = cluster
    long_bag = tmp_path / "long"
    write_sample_bag(long_bag, SampleRecordConfig(hours=2.0, seed=11), storage="mcap")
    out = tmp_path / "out"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    process = subprocess.Popen(
        cli_command("replay-archive", setup["bags"]["a"], long_bag, "--params",
                    setup["params"], "--out", out, "--workers", "1"),
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / "rec.csv.done").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert (out / "rec.csv.done").exists()
        time.sleep(0.3)
        assert not (out / "long.csv.done").exists(), "the long bag finished too early"
        os.killpg(process.pid, signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr, stderr
    assert sorted(p.name for p in out.iterdir()) == ["rec.csv", "rec.csv.done"]
    assert (out / "rec.csv").read_bytes() == setup["refs"]["a"].read_bytes()
    done = (out / "rec.csv").stat().st_mtime_ns

    result = run_cli("replay-archive", setup["bags"]["a"], long_bag, "--params",
                     setup["params"], "--out", out, "--scheduler", address)
    assert result.returncode == 0, result.stderr
    assert "1 replayed, 1 up to date" in result.stdout
    assert (out / "rec.csv").stat().st_mtime_ns == done
    replay_bag(long_bag, None, config_from_params_file(setup["params"]),
               csv_path=tmp_path / "long_ref.csv")
    assert (out / "long.csv").read_bytes() == (tmp_path / "long_ref.csv").read_bytes()


def test_missing_extra_is_one_line(setup, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    args = parse_cli("replay-archive", setup["bags"]["a"], "--params", setup["params"],
                     "--out", tmp_path / "out")
    assert args.run(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(ERROR) and "cable_buoy_ros[archive]" in err
    assert not (tmp_path / "out").exists()


def test_argument_errors(setup, tmp_path):
    args = parse_cli("replay-archive", setup["bags"]["a"], "--params", setup["params"],
                     "--out", tmp_path / "out", "--workers", "2", "--scheduler",
                     "tcp://127.0.0.1:1")
    assert args.run(args) == 2
    # argparse's: 99999 once spawned processes until the load average was 139
    for workers, text in (("0", "at least 1"), ("99999", "at most")):
        result = run_cli("replay-archive", setup["bags"]["a"], "--params", setup["params"],
                         "--out", tmp_path / "out", "--workers", workers)
        assert result.returncode == 2 and text in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    bad = parse_cli("replay-archive", setup["bags"]["a"], "--params", tmp_path / "none.yaml",
                    "--out", tmp_path / "out")
    assert bad.run(bad) == 2


def test_table_names_tell_equal_names_apart():
    names = archive.table_names([Path("/d/2024/m1/rec"), Path("/d/2024/m2/rec"),
                                 Path("/e/2024/m1/rec"), Path("/d/x.mcap"), Path("/d/y")])
    assert names == ["d__2024__m1__rec", "m2__rec", "e__2024__m1__rec", "x", "y"]
    assert len(set(names)) == len(names)
    # a bag named like the summary: its table was summary.csv, which the summary replaced
    assert archive.table_names([Path("/d/summary.mcap"), Path("/d/rec")]) == \
        ["summary~2", "rec"]


def test_a_table_store_is_shared_by_the_workers(setup, cluster, tmp_path):
    """``table_store``: the workers keep the fast path's tables in the one directory, and
    each bag's table is its single replay's within the fast path's 1e-9."""
    _, client = cluster
    params = tmp_path / "vt.yaml"
    params.write_text(setup["params"].read_text()
                      + '\n/**:\n  ros__parameters:\n    modes.model: "variable_tension"\n')
    bags = [setup["bags"]["a"], setup["bags"]["b"]]
    result = archive.run_archive(bags, tmp_path / "out", params=params, client=client,
                                 table_store=tmp_path / "tables")
    assert not result.failed
    assert len(list((tmp_path / "tables").glob("*.npz"))) >= 1
    config = config_from_params_file(params)
    for bag, name in zip(bags, ("a__rec", "b__rec")):
        replay_bag(bag, None, config, csv_path=tmp_path / f"{name}.ref.csv")
        reference, table = _rows(tmp_path / f"{name}.ref.csv"), _rows(tmp_path / "out" /
                                                                      f"{name}.csv")
        assert len(reference) == len(table)
        for expected, got in zip(reference, table):
            for column, text in expected.items():
                try:
                    value = float(text)
                except ValueError:
                    assert got[column] == text, column
                    continue
                assert abs(float(got[column]) - value) <= 1e-9 * abs(value), column
    assert result.table_store_problems == []
    # a damaged store: each bag still gets its table, and each damaged file is reported
    # once (workers meet the same file), named, as the CLI's warning lines show it
    damaged = sorted((tmp_path / "tables").glob("*.npz"))
    for path in damaged:
        path.write_bytes(b"not a table")
    stream = io.StringIO()
    again = archive.run_archive(bags, tmp_path / "again", params=params, client=client,
                                table_store=tmp_path / "tables", stream=stream,
                                warning_prefix="warning: ")
    assert not again.failed
    assert len(again.table_store_problems) == len(damaged)
    for path, problem in zip(damaged, sorted(again.table_store_problems)):
        assert problem.startswith(f"{path}: unreadable speed table")
    assert sorted(stream.getvalue().splitlines()) == [f"warning: {problem}" for problem
                                                       in sorted(again.table_store_problems)]
