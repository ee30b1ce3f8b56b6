"""Offline replay, CSV and plot, and the failure modes of the bag tools (no DDS)."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import math
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from bag_helpers import (ANALYSIS_TOPICS, REPO, TAUT_PARAMS, cli_command, read_topics, run_cli,
                         run_cli_batch, stamp_ns)
from cable_buoy_ros.bags.bag_io import BagError, BagReader, BagWriter, qos_sensor_data
from cable_buoy_ros.monitor.cdr import equilibrium_from_message, equilibrium_stamp_ns
from cable_buoy_ros.bags.replay import (OUTPUT_NAMES, ReplayConfig, config_from_params_file,
                                        output_topics, replay_bag)
import cable_buoy_ros.bags.replay as replay_module
from cable_buoy_ros.bags.sample_bag import write_sample_bag
from cable_buoy_ros.bags.sample_record import SampleRecordConfig
from cable_buoy_ros.physics import ParameterError

PARAMS = TAUT_PARAMS   # see bag_helpers
S = 1_000_000_000


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """A 20 min record (both storages) whose two parameter changes fall inside it."""
    root = tmp_path_factory.mktemp("bags")
    config = SampleRecordConfig(hours=1 / 3)
    out = {}
    for storage in ("sqlite3", "mcap"):
        out[storage] = root / f"rec_{storage}"
        write_sample_bag(out[storage], config, storage=storage)
    out["mcap-chunks"] = _chunky_bag(root / "rec_chunks")
    return out


def _chunky_bag(path: Path) -> Path:
    """80 s of /current at 1 Hz interleaved with 200 kB filler messages: many 1 MiB mcap
    chunks, so damage in the middle sits after intact currents (and replay stays fast)."""
    from std_msgs.msg import String
    from cable_buoy_ros.bags.sample_bag import current_message
    filler = String(data="x" * 200_000)
    t0 = 1_717_200_000 * 10**9
    with BagWriter(path, "mcap") as w:
        w.add_topic("/current", "geometry_msgs/msg/TwistStamped", qos_sensor_data())
        w.add_topic("/filler", "std_msgs/msg/String")
        for k in range(80):
            t = t0 + k * 10**9
            w.write("/current", t, current_message(t, 0.3 + 0.01 * k, 0.1))
            w.write("/filler", t + 5 * 10**8, filler)
    return path


@pytest.fixture(scope="module")
def replayed(bags, tmp_path_factory):
    root = tmp_path_factory.mktemp("replayed")
    result = run_cli("replay", bags["sqlite3"], root / "out", "--params", PARAMS,
                     "--csv", root / "out.csv")
    assert result.returncode == 0, result.stderr
    return root / "out", root / "out.csv", result


def _leftovers(directory: Path, keep: set[str]) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name not in keep)


def test_replay_publishes_what_the_node_publishes(bags, replayed):
    out, _, result = replayed
    assert "replayed 1202 messages" in result.stdout
    topics = list(output_topics()) + ["/current", "/buoy_parameters"]
    data = read_topics(out, topics)
    inputs = read_topics(bags["sqlite3"], ["/current", "/buoy_parameters"])
    with BagReader(out) as reader:
        assert list(reader.topics) == topics   # by default every output, in order
    # inputs are copied unchanged
    assert [t for t, _ in data["/current"]] == [t for t, _ in inputs["/current"]]
    n = len(data["/mooring_monitor/equilibrium"])
    for topic in ANALYSIS_TOPICS:
        assert len(data[topic]) == n
    input_stamps = {stamp_ns(m.header) for _, m in inputs["/current"]}
    analysed = [equilibrium_stamp_ns(equilibrium_from_message(m))
                for _, m in data["/mooring_monitor/equilibrium"]]
    assert set(analysed) <= input_stamps
    # every current is analysed unless it is within the 5 mm/s deadband, plus one
    # re-analysis per parameter change
    deadband = 0
    last = None
    for _, m in inputs["/current"]:
        v = np.array([m.twist.linear.x, m.twist.linear.y])
        if last is not None and np.hypot(*(v - last)) <= 0.005:
            deadband += 1
        else:
            last = v
    assert n == 1200 - deadband + 2
    # bag timestamps of outputs are the input's (record time); stamps in the headers too
    for (t, shape), (_, eq) in zip(data["/mooring_monitor/cable_shape"],
                                   data["/mooring_monitor/equilibrium"]):
        assert stamp_ns(shape.header) == equilibrium_stamp_ns(equilibrium_from_message(eq))
        assert t >= stamp_ns(shape.header)
    # diagnostics as diagnostic_updater publishes them: one per period of the record's
    # clock from the first input to the last, and at once when the level or message
    # changes (never one per analysis)
    diags = data["/diagnostics"]
    times = [t for t, _ in inputs["/current"]]
    ticks = (times[-1] - 1) // S + (-times[0] // S) + 1
    headlines = [(m.status[0].level[0], m.status[0].message) for _, m in diags]
    changes = sum(1 for a, b in zip([None] + headlines, headlines) if a != b)
    assert ticks <= len(diags) <= ticks + changes
    assert all(t % S == 0 or headlines[i] != headlines[i - 1]
               for i, (t, _) in enumerate(diags) if i)
    levels = {level for level, _ in headlines}
    assert levels <= {0, 1}  # OK / WARN (strumming, VIV) on this record, never ERROR or STALE
    assert {(m.status[0].name, m.status[0].hardware_id) for _, m in diags} == {
        ("/mooring_monitor: cable-buoy analysis", "mooring")}
    # the buoy mass change shows in the tension
    tensions = [equilibrium_from_message(m)["tension_buoy"]
                for _, m in data["/mooring_monitor/equilibrium"]]
    assert max(tensions) > 1100 and min(tensions) < 900
    # metadata: latched output QoS, node's fully-qualified names
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    profiles = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]
                for t in meta["topics_with_message_count"]}
    assert profiles["/mooring_monitor/equilibrium"]["durability"] == "transient_local"
    assert profiles["/mooring_monitor/equilibrium"]["depth"] == 1
    assert profiles["/current"]["reliability"] == "best_effort"


def test_replay_is_deterministic_and_storage_independent(bags, replayed, tmp_path):
    out, _, _ = replayed
    result = replay_bag(bags["mcap"], tmp_path / "again", config_from_params_file(PARAMS))
    assert result.outcomes["parameters_accepted"] == 2
    with BagReader(out) as a, BagReader(tmp_path / "again") as b:
        assert a.topics == b.topics
        assert a.message_count() == b.message_count()
        ma = [(m.topic, m.timestamp, m.data) for m in a.messages()]
        mb = [(m.topic, m.timestamp, m.data) for m in b.messages()]
    # bit-identical messages (one BLAS thread; cdr writes zeros into the CDR padding),
    # same order and stamps, whatever the storage
    assert len(ma) == len(mb) > 3000
    assert ma == mb
    assert (tmp_path / "again" / "again.mcap").is_file()


def _records(bag: Path) -> list[tuple[str, int, bytes]]:
    with BagReader(bag) as reader:
        return [(m.topic, m.timestamp, m.data) for m in reader.messages()]


@pytest.mark.parametrize("topics", [
    ("in_plane_frequencies", "out_of_plane_frequencies", "equilibrium",
     "in_plane_damping_ratios", "out_of_plane_damping_ratios", "diagnostics"),
    ("markers", "cable_shape"),     # no diagnostics (ticks without their content)
    ("diagnostics",),               # no analysis encoded
], ids=["without-shape-and-markers", "shape-and-markers", "diagnostics"])
def test_topic_subset_writes_the_default_replays_messages_of_those_topics(
        bags, replayed, tmp_path, topics):
    """--topics: the output bag declares and holds exactly the chosen outputs and the
    inputs, each message the one (same bytes, timestamp, order) of the default replay;
    the CSV does not change."""
    out, csv_path, _ = replayed
    cli = run_cli("replay", bags["sqlite3"], tmp_path / "subset", "--params", PARAMS,
                  "--csv", tmp_path / "subset.csv", "--topics", *topics)
    assert cli.returncode == 0, cli.stderr
    chosen = list(output_topics(names=topics))
    assert len(chosen) == len(topics)
    expected_topics = chosen + ["/current", "/buoy_parameters"]
    with BagReader(tmp_path / "subset") as reader:
        assert sorted(reader.topics) == sorted(expected_topics)
        counts = {topic: reader.message_count([topic]) for topic in chosen}
    assert all(counts.values()), counts
    reference = [record for record in _records(out) if record[0] in expected_topics]
    assert _records(tmp_path / "subset") == reference
    assert (tmp_path / "subset.csv").read_bytes() == csv_path.read_bytes()


def test_topics_of_the_replay_config_are_checked():
    config = ReplayConfig(topics=["diagnostics", "equilibrium", "equilibrium"])
    assert config.topics == ("equilibrium", "diagnostics")   # publication order, once
    assert ReplayConfig().topics is None
    assert OUTPUT_NAMES[-1] == "diagnostics" and len(OUTPUT_NAMES) == len(output_topics())
    for topics, text in ((["equilibrium", "shape"], "unknown output topic 'shape' (valid: "
                          + ", ".join(OUTPUT_NAMES) + ")"),
                         ([], "topics names no output"),
                         ("equilibrium", "topics must be a sequence of output names, not "
                          "the string 'equilibrium'")):
        with pytest.raises(ParameterError, match="^" + re.escape(text)):
            ReplayConfig(topics=topics)


def test_unknown_topic_exit_2_one_line_nothing_written(bags, tmp_path):
    out_dir = tmp_path / "outputs"
    out_dir.mkdir()
    result = run_cli("replay", bags["mcap"], out_dir / "out", "--csv", out_dir / "out.csv",
                     "--topics", "equilibrium", "cable_shapes")
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert lines == ["cable-buoy replay: error: unknown output topic 'cable_shapes' (valid: "
                     + ", ".join(OUTPUT_NAMES) + ")"]
    assert result.stdout == ""
    assert list(out_dir.iterdir()) == []


def test_csv_columns_and_rows(replayed):
    _, csv_path, _ = replayed
    with csv_path.open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 1200 + 2  # one per current, one per parameter re-analysis
    first = rows[0]
    for column in ("time", "current_east", "current_north", "speed", "tension_buoy",
                   "tension_anchor", "in_plane_hz_1", "in_plane_hz_6", "out_of_plane_hz_1",
                   "viv_state"):
        assert column in first
    assert {r["viv_state"] for r in rows} <= {"warning", "clear"}
    assert {r["outcome"] for r in rows} <= {"ok", "deadband"}
    assert [r["cause"] for r in rows].count("parameters") == 2
    times = [float(r["time"]) for r in rows]
    assert times == sorted(times)
    speed = np.array([float(r["speed"]) for r in rows])
    east = np.array([float(r["current_east"]) for r in rows])
    north = np.array([float(r["current_north"]) for r in rows])
    assert np.allclose(speed, np.hypot(east, north), rtol=1e-8)
    f1 = np.array([float(r["in_plane_hz_1"]) for r in rows])
    assert np.all((f1 > 0.03) & (f1 < 0.1))


def test_csv_cells_before_an_analysis_and_across_mode_count_changes(tmp_path):
    """The CSV keeps the initial mode count's columns: a later count's frequencies are cut
    or left empty, each the direct analysis's; a row before any analysis has no analysis
    cells.  As :mod:`csv` reads them back."""
    from cable_buoy_ros.bags.sample_bag import current_message, params_message
    from cable_buoy_ros import physics
    bag, t0 = tmp_path / "counts", 1_717_200_000 * S
    inputs = [("/current", (math.nan, 0.1)), ("/current", (0.4, 0.1)),
              ("/buoy_parameters", "modes.count: 3"), ("/current", (0.6, 0.2)),
              ("/buoy_parameters", "modes.count: 8"), ("/current", (0.8, -0.3))]
    with BagWriter(bag, "mcap") as w:
        w.add_topic("/current", "geometry_msgs/msg/TwistStamped", qos_sensor_data())
        w.add_topic("/buoy_parameters", "std_msgs/msg/String")
        for k, (topic, value) in enumerate(inputs):
            t = t0 + k * S
            w.write(topic, t, current_message(t, *value) if topic == "/current"
                    else params_message(value))
    config = config_from_params_file(PARAMS)
    replay_bag(bag, None, config, csv_path=tmp_path / "counts.csv")
    with (tmp_path / "counts.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["cause"], r["outcome"]) for r in rows] == [
        ("current", "rejected"), ("current", "ok"), ("parameters", "ok"), ("current", "ok"),
        ("parameters", "ok"), ("current", "ok")]
    frequency_columns = [f"{family}_hz_{k}" for family in ("in_plane", "out_of_plane")
                         for k in range(1, 7)]
    analysis_columns = ["analysis_stamp", "tension_buoy", "tension_anchor",
                        "angle_buoy_deg", "angle_anchor_deg"] + frequency_columns
    assert all(rows[0][c] == "" for c in analysis_columns)
    # rejected, so still none received: STALE outranks the ERROR
    assert rows[0]["viv_state"] == "clear" and rows[0]["status_level"] == "3"
    system, settings = physics.system_from_mapping(config.parameters), \
        physics.settings_from_mapping(config.parameters)
    for row, current, count in ((rows[1], (0.4, 0.1), 6), (rows[3], (0.6, 0.2), 3),
                                (rows[5], (0.8, -0.3), 8)):
        direct = physics.analyze(system, *current,
                                 dataclasses.replace(settings, mode_count=count))
        for family, hz in (("in_plane", direct.in_plane_hz),
                           ("out_of_plane", direct.out_of_plane_hz)):
            cells = [row[f"{family}_hz_{k}"] for k in range(1, 7)]
            shown = min(count, 6)
            assert cells[shown:] == [""] * (6 - shown)
            np.testing.assert_allclose([float(c) for c in cells[:shown]], hz[:6],
                                       rtol=1e-9)
        assert float(row["tension_buoy"]) == pytest.approx(
            float(direct.equilibrium.tension_at_buoy), rel=1e-9)
        assert float(row["analysis_stamp"]) == pytest.approx(float(row["time"]))
    assert "in_plane_hz_7" not in rows[5]


def test_plot_from_bag_and_csv(replayed, tmp_path):
    out, csv_path, _ = replayed
    for source, name in ((out, "bag.png"), (csv_path, "csv.png")):
        result = run_cli("plot", source, "--out", tmp_path / name)
        assert result.returncode == 0, result.stderr
        assert "tension at buoy" in result.stdout
        data = (tmp_path / name).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 20000
    assert _leftovers(tmp_path, {"bag.png", "csv.png"}) == []
    from cable_buoy_ros.tools.plotting import load_results, summarize
    a, b = summarize(load_results(out)), summarize(load_results(csv_path))
    assert a["updates"] == b["updates"]
    assert a["tension_buoy"] == pytest.approx(b["tension_buoy"], rel=1e-8)
    assert len(a["viv_intervals"]) == len(b["viv_intervals"])


# ------------------------------------------------------------------ failures
def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _storage_file(bag: Path) -> Path:
    return next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))


def _truncate(bag: Path, fraction: float) -> Path:
    f = _storage_file(bag)
    data = f.read_bytes()
    f.write_bytes(data[:int(len(data) * fraction)])
    return bag


def _corrupt(bag: Path) -> Path:
    f = _storage_file(bag)
    data = bytearray(f.read_bytes())
    rng = np.random.default_rng(7)
    start = len(data) // 2
    data[start:start + 4000] = rng.integers(0, 256, 4000, dtype=np.uint8).tobytes()
    f.write_bytes(bytes(data))
    return bag


def _corrupt_record(bag: Path, marker: bytes = b"enu\x00", nth: int = 40) -> Path:
    """Overwrite the bytes around the ``nth`` occurrence of ``marker`` (inside a /current
    message): the record structure breaks there, as with a bad disk block."""
    f = _storage_file(bag)
    data = bytearray(f.read_bytes())
    pos = -1
    for _ in range(nth):
        pos = data.index(marker, pos + 1)
    data[pos - 64:pos + 64] = b"\xff" * 128
    f.write_bytes(bytes(data))
    return bag


def _wrong_typed(path: Path) -> Path:
    from std_msgs.msg import String
    with BagWriter(path, "sqlite3") as w:
        w.add_topic("/current", "std_msgs/msg/String", qos_sensor_data())
        w.write("/current", 1, String(data="1.0 m/s"))
    return path


def _layoutless_equilibrium(path: Path) -> Path:
    """An output bag whose ``~/equilibrium`` has the right type but no layout."""
    from std_msgs.msg import Float64MultiArray
    with BagWriter(path, "mcap") as w:
        w.add_topic("/mooring_monitor/equilibrium", "std_msgs/msg/Float64MultiArray")
        w.write("/mooring_monitor/equilibrium", 1, Float64MultiArray(data=[1.0, 2.0]))
    return path


def _empty(path: Path) -> Path:
    with BagWriter(path, "mcap") as w:
        w.add_topic("/current", "geometry_msgs/msg/TwistStamped", qos_sensor_data())
    return path


def _no_current(path: Path) -> Path:
    from std_msgs.msg import String
    with BagWriter(path, "sqlite3") as w:
        w.add_topic("/buoy_parameters", "std_msgs/msg/String")
        w.write("/buoy_parameters", 1, String(data="{buoy.mass: 60.0}"))
    return path


CASES = {
    "truncated-mcap": (lambda b, d: _truncate(_copy(b["mcap"], d), 0.6),
                       ["truncated", "topic /current", "message offset"]),
    "truncated-sqlite3": (lambda b, d: _truncate(_copy(b["sqlite3"], d), 0.6),
                          ["truncated at byte"]),
    "corrupt-mcap": (lambda b, d: _corrupt_record(_copy(b["mcap-chunks"], d)),
                     ["corrupt", "topic /current", "message offset"]),
    "corrupt-mcap-first-chunk": (lambda b, d: _corrupt(_copy(b["mcap"], d)),
                                 ["corrupt", "no message is readable"]),
    "corrupt-sqlite3": (lambda b, d: _corrupt(_copy(b["sqlite3"], d)), ["malformed"]),
    "wrong-type": (lambda b, d: _wrong_typed(d),
                   ["/current has type std_msgs/msg/String, expected "
                    "geometry_msgs/msg/TwistStamped"]),
    "empty": (lambda b, d: _empty(d), ["no messages on /current"]),
    "no-current-topic": (lambda b, d: _no_current(d), ["no /current topic"]),
    "not-a-bag": (lambda b, d: (d.mkdir(), d)[1], ["no metadata.yaml"]),
    "missing": (lambda b, d: d, ["no such bag"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_bag_exit_2_one_line_nothing_written(bags, tmp_path, case):
    make, expected = CASES[case]
    bad = make(bags, tmp_path / "bad")
    out_dir = tmp_path / "outputs"
    out_dir.mkdir()
    result = run_cli("replay", bad, out_dir / "out", "--csv", out_dir / "out.csv")
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("cable-buoy replay: error: ")
    for text in expected:
        assert text in lines[0]
    assert "Traceback" not in result.stderr
    assert list(out_dir.iterdir()) == []  # no bag, no CSV, no temporary files


def test_truncated_mcap_error_names_the_last_good_message(bags, tmp_path):
    bad = _truncate(_copy(bags["mcap-chunks"], tmp_path / "bad"), 0.5)
    with pytest.raises(BagError) as info:
        with BagReader(bad) as reader:
            list(reader.messages())
    err = info.value
    assert err.topic in ("/current", "/filler") and err.offset > 10 and err.timestamp > 0
    assert "truncated" in str(err)
    with BagReader(bags["mcap-chunks"]) as reader:
        good = list(reader.messages())
    assert good[err.offset].timestamp == err.timestamp  # really the last intact one


def test_other_user_errors_exit_2(bags, tmp_path):
    (tmp_path / "exists").mkdir()
    bad_params = tmp_path / "bad.yaml"
    bad_params.write_text("mooring_monitor:\n  ros__parameters:\n    buoy:\n      mass: -3.0\n")
    old_csv = tmp_path / "old.csv"
    old_csv.write_text("kept\n")
    held = _copy(bags["sqlite3"], tmp_path / "holder" / "in")
    before = {p.name: p.read_bytes() for p in held.iterdir()}
    cases = [
        (["replay", bags["mcap"], tmp_path / "exists"], "exists already (remove it, choose "
                                                         "another name or --force)"),
        # each once lost data: an existing CSV replaced without --force, the input bag's
        # own file overwritten by the CSV, the directory holding the input deleted by
        # --force, a directory of other things (or ".") replaced by a bag
        (["replay", bags["mcap"], "--csv", old_csv], "exists already (remove it, choose "
                                                      "another name or --force)"),
        (["replay", held, "--csv", _storage_file(held), "--force"], "overwrite the input"),
        (["replay", held, tmp_path / "holder", "--force"], "holds the input"),
        (["replay", bags["mcap"], tmp_path / "exists", "--force"], "is not a bag"),
        (["make-sample-bag", tmp_path / "exists", "--force", "--hours", "0.01"],
         "is not a bag"),
        (["replay", bags["mcap"], tmp_path / "same", "--csv", tmp_path / "same"],
         "two outputs are the same path"),
        (["plot", old_csv, "--out", old_csv], "overwrite the input"),
        (["plot", bags["mcap"], "--out", tmp_path / "p.xyz"], "cannot write an image"),
        (["plot", _layoutless_equilibrium(tmp_path / "layoutless"), "--out",
          tmp_path / "p.png"], "unreadable equilibrium message"),       # a ValueError
        (["make-sample-bag", tmp_path / "s", "--hours", "1e305"], "would end after"),   # overflow
        (["replay", bags["mcap"], "--csv", tmp_path / "x.csv", "--build-workers", "99999"],
         "at most"),
        (["replay", bags["mcap"], tmp_path / "o1", "--params", tmp_path / "nope.yaml"],
         "not found"),
        (["replay", bags["mcap"], tmp_path / "o2", "--params", bad_params], "buoy.mass"),
        (["replay", bags["mcap"], tmp_path / "o3", "--storage", "sqlite3", "--compress"],
         "mcap"),
        (["plot", tmp_path / "nothing", "--out", tmp_path / "x.png"], "no such"),
        (["plot", bags["mcap"], "--out", tmp_path / "x.png"], "not an output bag"),
        (["make-sample-bag", tmp_path / "s", "--hours", "-1"], "positive"),
        # header stamps are int32 seconds: refused before anything is written
        (["make-sample-bag", tmp_path / "s", "--hours", "119524"],
         "would end after 2038-01-19T03:14:07Z"),
        (["replay", bags["mcap"]], "nothing to write"),
        (["replay", bags["mcap"], "--csv", tmp_path / "x.csv", "--build-workers", "0"],
         "--build-workers"),
    ]
    results = run_cli_batch(*(args for args, _ in cases))
    for (args, text), result in zip(cases, results):
        assert result.returncode == 2, (args, result.stderr)
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert text in result.stderr, (text, result.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "exists", "holder",
                                                          "layoutless", "old.csv"]
    assert old_csv.read_text() == "kept\n" and not any((tmp_path / "exists").iterdir())
    assert sorted(p.name for p in (tmp_path / "holder").iterdir()) == ["in"]
    assert {p.name: p.read_bytes() for p in held.iterdir()} == before


def _children(pid: int) -> set[int]:
    """The processes ``pid`` started (Linux /proc)."""
    children = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            children.update(map(int, (task / "children").read_text().split()))
    return children


@pytest.mark.parametrize("build_workers", [1, 2])
def test_ctrl_c_leaves_nothing_behind(tmp_path, build_workers):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it): exit 130, no
    traceback, no output, and no process of the table's builders left (with
    ``--build-workers 2`` it lands as soon as they are started, while they import: they
    must not take it)."""
    bag = tmp_path / "long"
    write_sample_bag(bag, SampleRecordConfig(hours=6.0), storage="mcap")
    out_dir = tmp_path / "outputs"
    out_dir.mkdir()
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO)
    process = subprocess.Popen(cli_command("replay", bag, out_dir / "out", "--csv",
                                           out_dir / "out.csv", "--build-workers",
                                           str(build_workers)),
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True)
    # wait until it is writing (temporary outputs exist) and its builders exist, interrupt
    deadline = time.monotonic() + 30
    while not any(out_dir.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert any(p.name.endswith(".partial") or ".partial" in p.name for p in out_dir.iterdir())
    while build_workers > 1 and len(_children(process.pid)) < build_workers and \
            time.monotonic() < deadline:
        time.sleep(0.05)
    children = _children(process.pid)
    assert len(children) >= (build_workers if build_workers > 1 else 0)
    if build_workers == 1:
        time.sleep(0.5)
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert list(out_dir.iterdir()) == []
    deadline = time.monotonic() + 10
    while any(Path(f"/proc/{child}").exists() for child in children) and \
            time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(Path(f"/proc/{child}").exists() for child in children)


def test_csv_without_output_bag_is_the_same_csv(bags, replayed, tmp_path):
    """A CSV-only replay skips building the node's messages, and nothing else: same rows,
    same counts of what the node would have published."""
    _, csv_path, _ = replayed
    with_bag = replay_bag(bags["sqlite3"], tmp_path / "bag", config_from_params_file(PARAMS),
                          csv_path=tmp_path / "with_bag.csv")
    csv_only = replay_bag(bags["sqlite3"], None, config_from_params_file(PARAMS),
                          csv_path=tmp_path / "only.csv")
    cli = run_cli("replay", bags["sqlite3"], "--params", PARAMS, "--csv", tmp_path / "cli.csv")
    assert cli.returncode == 0, cli.stderr
    assert (tmp_path / "cli.csv").read_bytes() == csv_path.read_bytes()
    assert (tmp_path / "only.csv").read_bytes() == (tmp_path / "with_bag.csv").read_bytes() \
        == csv_path.read_bytes()
    assert csv_only.outputs == with_bag.outputs
    with BagReader(tmp_path / "bag") as reader:
        assert with_bag.outputs == {topic: reader.message_count([topic])
                                    for topic in output_topics()}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "cli.csv", "only.csv",
                                                          "with_bag.csv"]


def test_chunks_and_batched_analyses_change_nothing(bags, tmp_path, monkeypatch):
    """The replay's speed-ups leave its output alone: chunk boundaries anywhere (inside a
    run of currents, next to a parameter message) and batched analyses give the bag of a
    replay that takes one message at a time and analyses each current with analyze()."""
    import cable_buoy_ros.bags.replay as replay
    from cable_buoy_ros.physics import InfeasibleSystemError

    config = config_from_params_file(PARAMS)
    config.parameters["modes.model"] = "taut"
    batched = replay_bag(bags["mcap"], tmp_path / "batched", config)
    assert batched.outcomes["parameters_accepted"] == 2
    monkeypatch.setattr(replay, "CHUNK_MESSAGES", 97)
    chunked = replay_bag(bags["mcap"], tmp_path / "chunked", config)

    def no_batch(*args, **kwargs):
        raise InfeasibleSystemError("batches disabled for this test")

    monkeypatch.setattr(replay.physics, "analyze_batch", no_batch)
    monkeypatch.setattr(replay, "CHUNK_MESSAGES", 1)
    single = replay_bag(bags["mcap"], tmp_path / "single", config)
    assert batched.outputs == chunked.outputs == single.outputs
    assert batched.monitor_counts == single.monitor_counts

    def messages_of(name):
        with BagReader(tmp_path / name) as reader:
            return [(m.topic, m.timestamp, m.data) for m in reader.messages()]

    reference = messages_of("single")
    assert len(reference) == sum(single.outputs.values()) + single.messages_read
    for name in ("batched", "chunked"):
        got = messages_of(name)
        assert [(t, s) for t, s, _ in got] == [(t, s) for t, s, _ in reference]
        assert [d for _, _, d in got] == [d for _, _, d in reference], name


def _worst_csv_difference(path_a: Path, path_b: Path) -> float:
    """Largest relative difference of two CSVs' numbers (their text cells must be equal)."""
    with open(path_a) as a, open(path_b) as b:
        one, two = list(csv.reader(a)), list(csv.reader(b))
    assert one[0] == two[0] and len(one) == len(two)
    worst = 0.0
    for row_one, row_two in zip(one[1:], two[1:]):
        for x, y in zip(row_one, row_two):
            try:
                fx, fy = float(x), float(y)
            except ValueError:
                assert x == y
                continue
            worst = max(worst, abs(fx - fy) / max(abs(fx), 1e-300))
    return worst


def test_tables_built_by_worker_processes_are_those_one_process_builds(bags, tmp_path):
    """``build_workers`` (``--build-workers N``): the record's three tables built by two
    spawned processes are the ones the replay's own process builds, bit for bit, and so
    is the CSV."""
    config = config_from_params_file(PARAMS)
    config.parameters["modes.model"] = "variable_tension"
    for name, workers in (("one", 1), ("two", 2)):
        config.options["table_store"] = str(tmp_path / name)
        result = replay_bag(bags["mcap"], None, config, csv_path=tmp_path / f"{name}.csv",
                            build_workers=workers)
        assert result.table_store_problems == []
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()
    files = {name: sorted((tmp_path / name).glob("*.npz")) for name in ("one", "two")}
    assert [p.name for p in files["one"]] == [p.name for p in files["two"]]
    assert len(files["one"]) == 3
    for one, two in zip(files["one"], files["two"]):
        with np.load(one) as a, np.load(two) as b:
            assert sorted(a.files) == sorted(b.files)
            assert any(key.endswith(".coefficients") for key in a.files)
            for key in a.files:
                assert np.array_equal(a[key], b[key], equal_nan=True), (one.name, key)


def test_a_kept_table_spares_the_next_replay_its_building(bags, tmp_path, monkeypatch):
    """With ``table_store`` a replay keeps the pieces it built, and the currents it met on
    the others; the next replay of the record starts from them: no table started, no
    piece built again, only those whose currents of both runs now pay for them
    (PIECE_AFTER), no more direct computations than the first, and its CSV is the
    first's within the fast path's 1e-9."""
    from cable_buoy_ros.physics import PIECE_AFTER, SpeedTable, analysis, speed_table

    counts = {}

    def counted(name, function):
        def call(*args, **kwargs):
            counts[name] += 1
            return function(*args, **kwargs)
        return call

    monkeypatch.setattr(analysis, "analyze", counted("direct", analysis.analyze))
    monkeypatch.setattr(replay_module.physics, "analyze", analysis.analyze)
    monkeypatch.setattr(speed_table, "_sample", counted("samples", speed_table._sample))
    monkeypatch.setattr(SpeedTable, "__init__", counted("tables", SpeedTable.__init__))
    build_piece = SpeedTable.build_piece

    def counted_build(table, index):
        counts["pieces"] += not table.is_built(index)
        return build_piece(table, index)

    monkeypatch.setattr(SpeedTable, "build_piece", counted_build)
    config = config_from_params_file(PARAMS)
    config.parameters["modes.model"] = "variable_tension"
    config.options["table_store"] = str(tmp_path / "tables")
    runs, met = [], []
    for name in ("first.csv", "second.csv"):
        counts.update(direct=0, samples=0, tables=0, pieces=0)
        result = replay_bag(bags["mcap"], None, config, csv_path=tmp_path / name)
        runs.append((dict(counts), result))
        met.append([count for path in sorted((tmp_path / "tables").glob("*.npz"))
                    for _, count in np.load(path)["currents_met"]])
    (first, first_result), (second, second_result) = runs
    # the record's three parameter sets each started a table and built what paid
    assert first["tables"] == 3 and first["pieces"] >= 3
    assert len(list((tmp_path / "tables").glob("*.npz"))) == 3
    # the same record again: a piece met by half of PIECE_AFTER or more is due now
    assert second["tables"] == 0
    assert second["pieces"] == sum(count >= PIECE_AFTER / 2 for count in met[0]) >= 1
    assert sorted(met[1]) == sorted(2 * count for count in met[0] if count < PIECE_AFTER / 2)
    assert second["direct"] <= first["direct"]
    assert first_result.outcomes == second_result.outcomes
    assert second_result.table_store_problems == []
    assert _worst_csv_difference(tmp_path / "first.csv", tmp_path / "second.csv") <= 1e-9
    # a directory that cannot be made is a configuration error, before anything is written
    (tmp_path / "file").write_text("")
    config.options["table_store"] = str(tmp_path / "file" / "tables")
    with pytest.raises(BagError, match="table_store"):
        replay_bag(bags["mcap"], None, config, csv_path=tmp_path / "third.csv")
    assert not (tmp_path / "third.csv").exists()


def test_blas_threads_change_the_numbers_only_within_rounding(bags, replayed, tmp_path):
    """One BLAS thread (the default) is bit-reproducible; threaded OpenBLAS splits its sums
    by load, so more threads may change the last digits, and never more (README,
    "Determinism")."""
    _, csv_path, _ = replayed
    config = config_from_params_file(PARAMS)
    config.options["blas_threads"] = 2
    replay_bag(bags["sqlite3"], None, config, csv_path=tmp_path / "threads2.csv")
    assert _worst_csv_difference(csv_path, tmp_path / "threads2.csv") <= 1e-9


def test_replay_builds_a_fast_path_piece_only_where_currents_keep_falling():
    from cable_buoy_ros.bags.replay import BatchedAnalyze
    from cable_buoy_ros.physics import PIECE_AFTER, AnalysisSettings, SystemParameters, analyze
    system, settings = SystemParameters(), AnalysisSettings(model="variable_tension")
    batched = BatchedAnalyze()
    rng = np.random.default_rng(3)
    busy = [(float(v), 0.05) for v in rng.uniform(0.55, 0.7, 2 * PIECE_AFTER + 20)]
    rare = [(1.6, 0.0), (1.61, 0.0)]                 # two currents: not worth a piece
    for start in range(0, len(busy), 64):
        batched.prepare(system, settings, busy[start:start + 64] + rare)
    table = batched.table
    assert table is not None
    assert table.is_built(table.base_index(0.6))
    assert not table.is_built(table.base_index(1.6))
    assert table.built_count == 1
    for east, north in busy[-64:] + rare:
        fast, direct = batched(system, east, north, settings), analyze(system, east, north,
                                                                        settings)
        np.testing.assert_allclose(fast.in_plane_hz, direct.in_plane_hz, rtol=1e-9)
        assert [a.classification for a in fast.shedding] == \
            [a.classification for a in direct.shedding]
