"""The synthetic current record and the bags make-sample-bag writes (no DDS)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from bag_helpers import REPO, run_cli
from cable_buoy_ros.bags.bag_io import BagReader
from cable_buoy_ros.bags.sample_record import (LAST_STAMP_NS, M2_PERIOD_S,
                                               SampleRecordConfig, current_chunks,
                                               generate_current, parameter_events,
                                               record_events)


@pytest.fixture(scope="module")
def long_record():
    """Three days at 1 Hz: long enough to resolve M2 from S2-like leakage and the drift."""
    config = SampleRecordConfig(hours=72.0)
    return config, generate_current(config)


def test_m2_period_recovered_by_fft(long_record):
    config, rec = long_record
    # project on the principal axis (largest variance) and take the spectrum peak
    uv = np.vstack([rec.east - rec.east.mean(), rec.north - rec.north.mean()])
    w, v = np.linalg.eigh(np.cov(uv))
    major = v[:, np.argmax(w)] @ uv
    n = len(major)
    padded = 16 * n  # zero padding: frequency resolution well below 1 %
    spectrum = np.abs(np.fft.rfft(major * np.hanning(n), padded))
    freqs = np.fft.rfftfreq(padded, d=1.0 / config.rate_hz)
    band = freqs > 1.0 / (3 * 86400)  # ignore the slow drift
    peak = freqs[band][np.argmax(spectrum[band])]
    assert 1.0 / peak == pytest.approx(M2_PERIOD_S, rel=0.005)
    # and a least-squares fit of a sinusoid at free frequency agrees closely
    t = (rec.stamp_ns - rec.stamp_ns[0]) / 1e9

    def residual(period):
        basis = np.column_stack([np.sin(2 * np.pi * t / period), np.cos(2 * np.pi * t / period),
                                 np.ones_like(t)])
        coef, res, *_ = np.linalg.lstsq(basis, major, rcond=None)
        return float(res[0]), math.hypot(coef[0], coef[1])

    periods = np.linspace(0.97, 1.03, 61) * M2_PERIOD_S
    best = periods[np.argmin([residual(p)[0] for p in periods])]
    assert best == pytest.approx(M2_PERIOD_S, rel=0.002)
    assert residual(best)[1] == pytest.approx(config.tidal_amplitude, rel=0.05)


def test_speed_range_and_direction_change(long_record):
    config, rec = long_record
    speed = rec.speed
    assert speed.min() < 0.1  # slack water
    assert 1.3 < speed.max() < 1.7  # peak flood, realistic for a tidal channel
    assert np.percentile(speed, 90) > 1.0
    heading = np.degrees(np.arctan2(rec.north, rec.east))
    fast = speed > 0.8
    flood = np.cos(np.radians(heading - config.tidal_major_heading_deg)) > 0
    assert (fast & flood).sum() > 0.1 * len(speed) and (fast & ~flood).sum() > 0.1 * len(speed)
    mean_flood = np.degrees(np.arctan2(rec.north[fast & flood].mean(),
                                       rec.east[fast & flood].mean()))
    mean_ebb = np.degrees(np.arctan2(rec.north[fast & ~flood].mean(),
                                     rec.east[fast & ~flood].mean()))
    reversal = abs((mean_flood - mean_ebb + 180) % 360 - 180)
    assert reversal > 150  # the tide reverses the flow direction


def test_default_record_spans_the_viv_states():
    rec = generate_current(SampleRecordConfig())
    assert rec.speed.min() < 0.05 and 1.4 < rec.speed.max() < 1.6
    assert len(rec.stamp_ns) == round(12.42 * 3600)


def test_turbulence_is_ar1_with_the_configured_statistics():
    config = SampleRecordConfig(hours=48.0, tidal_amplitude=0.0, drift_speed=0.0,
                                drift_speed_variation=0.0)
    rec = generate_current(config)
    for x in (rec.east, rec.north):
        assert x.std() == pytest.approx(config.turbulence_std, rel=0.1)
        lag = int(config.turbulence_timescale_s)
        rho = np.corrcoef(x[:-lag], x[lag:])[0, 1]
        assert rho == pytest.approx(math.exp(-1.0), abs=0.08)


def test_reproducible_and_chunking_independent():
    config = SampleRecordConfig(hours=2.5)
    a = generate_current(config)
    b = generate_current(config)
    assert np.array_equal(a.east, b.east) and np.array_equal(a.north, b.north)
    chunks = list(current_chunks(config, chunk_size=977))
    assert max(len(c.stamp_ns) for c in chunks) == 977
    assert np.array_equal(np.concatenate([c.east for c in chunks]), a.east)
    assert np.array_equal(np.concatenate([c.stamp_ns for c in chunks]), a.stamp_ns)
    other = generate_current(replace(config, seed=config.seed + 1))
    assert not np.array_equal(other.east, a.east)
    # a longer record starts with the same turbulence (fixed random block layout); the
    # veer is placed at a fraction of the record, so leave it out here
    steady = replace(config, drift_veer_deg=0.0)
    short, longer = generate_current(steady), generate_current(replace(steady, hours=3.0))
    assert np.array_equal(longer.east[:len(short.east)], short.east)


def test_parameter_changes_are_valid_yaml_between_samples():
    config = SampleRecordConfig()
    events = parameter_events(config)
    assert len(events) == 2
    masses = [yaml.safe_load(e.text)["buoy.mass"] for e in events]
    assert masses == [80.0, 50.0]
    period = config.period_ns
    for e in events:
        assert (e.stamp_ns - config.start_ns) % period == period // 2
    stamps = [t for t, _, _ in record_events(replace(config, hours=1.0))]
    assert stamps == sorted(stamps)


def test_a_record_ends_where_header_stamps_end():
    """builtin_interfaces/Time holds int32 seconds: the last sample of a record may fall on
    2038-01-19T03:14:07Z, not a second later (checked before anything is generated)."""
    start = LAST_STAMP_NS - 3599 * 10**9
    assert LAST_STAMP_NS == 2_147_483_647 * 10**9
    last = list(current_chunks(SampleRecordConfig(hours=1.0, start_ns=start)))[-1]
    assert last.stamp_ns[-1] == LAST_STAMP_NS
    with pytest.raises(ValueError, match="would end after 2038-01-19T03:14:07Z"):
        SampleRecordConfig(hours=1.0, start_ns=start + 10**9)
    with pytest.raises(ValueError, match="start_ns"):
        SampleRecordConfig(start_ns=-1)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_make_sample_bag_writes_a_bag_ros2_bag_play_accepts(tmp_path, storage):
    out = tmp_path / "rec"
    result = run_cli("make-sample-bag", out, "--hours", "0.5", "--storage", storage)
    assert result.returncode == 0, result.stderr
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9  # Jazzy's rosbag2 format
    assert meta["storage_identifier"] == storage
    for rel in meta["relative_file_paths"]:
        assert (out / rel).is_file()
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(topics) == {"/current", "/buoy_parameters"}
    current = topics["/current"]["topic_metadata"]
    assert current["type"] == "geometry_msgs/msg/TwistStamped"
    assert current["serialization_format"] == "cdr"
    assert current["offered_qos_profiles"][0]["reliability"] == "best_effort"
    params = topics["/buoy_parameters"]["topic_metadata"]
    assert params["type"] == "std_msgs/msg/String"
    assert params["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert topics["/current"]["message_count"] == 1800
    assert topics["/buoy_parameters"]["message_count"] == 2
    # type hashes are the ones the installed ROS interfaces declare
    for topic in topics.values():
        pkg, _, name = topic["topic_metadata"]["type"].split("/")
        desc = json.loads(_interface_json(pkg, name).read_text())
        assert topic["topic_metadata"]["type_description_hash"] == \
            desc["type_hashes"][0]["hash_string"]
    # messages: header.stamp = bag timestamp, frame 'enu', 1 Hz
    with BagReader(out) as reader:
        stamps = []
        for bag_msg, msg in reader.decoded():
            if bag_msg.topic == "/current":
                assert msg.header.frame_id == "enu"
                assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == \
                    bag_msg.timestamp
                stamps.append(bag_msg.timestamp)
            else:
                assert "buoy.mass" in yaml.safe_load(msg.data)
        assert np.all(np.diff(stamps) == 10**9)


def _interface_json(pkg: str, name: str) -> Path:
    """share/<pkg>/msg/<name>.json of the installed interface (ament index or this prefix)."""
    import os
    import sys
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in prefixes + [sys.prefix]:
        path = Path(prefix) / "share" / pkg / "msg" / f"{name}.json"
        if path.is_file():
            return path
    pytest.skip(f"no type description of {pkg}/msg/{name} installed")


def test_bundled_sample_is_small_and_what_the_generator_makes(tmp_path):
    from cable_buoy_ros.resources import share_path
    bundled = share_path("data", "sample_current")
    assert bundled == REPO / "data" / "sample_current"
    size = sum(f.stat().st_size for f in bundled.iterdir())
    assert size <= 2 * 1024 * 1024
    fresh = tmp_path / "sample_current"
    result = run_cli("make-sample-bag", fresh, "--storage", "mcap")
    assert result.returncode == 0, result.stderr
    with BagReader(bundled) as a, BagReader(fresh) as b:
        assert a.topics == b.topics
        assert a.message_count() == b.message_count() == 44714
        for x, y in zip(a.messages(), b.messages()):
            assert (x.topic, x.timestamp, x.data) == (y.topic, y.timestamp, y.data)


def test_make_sample_bag_refuses_to_overwrite(tmp_path):
    out = tmp_path / "rec"
    out.mkdir()
    result = run_cli("make-sample-bag", out, "--hours", "0.01")
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "exists already" in result.stderr
    assert list(tmp_path.iterdir()) == [out] and not list(out.iterdir())
