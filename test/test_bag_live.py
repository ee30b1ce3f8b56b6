"""Bag -> live node over DDS -> recorded outputs equal the offline replay (real processes).

The node runs as a subprocess with ``use_sim_time``, ``bag_player`` as a
subprocess publishing the bag and ``/clock``, the recorder in the test on the
simulated clock.  The offline ``replay`` of the same bag must give the same
analyses (same stamps, values within float tolerance) and every diagnostic
status the replay writes must be one the node published.
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from bag_helpers import (ANALYSIS_TOPICS, TAUT_PARAMS, compare_analysis_outputs,
                         headline_changes, read_topics, run_cli)
from conftest import node_environment
from cable_buoy_ros.bags.recorder import BagRecorder
from cable_buoy_ros.bags.replay import config_from_params_file, output_topics, replay_bag
from cable_buoy_ros.bags.sample_bag import write_sample_bag
from cable_buoy_ros.bags.sample_record import SampleRecordConfig

PARAMS = TAUT_PARAMS   # see bag_helpers
RATE = 10.0  # 100 ms between currents: the node (1-2 ms per taut analysis) never coalesces
#             on a 2-core machine running the tests.  Measured: with both cores also pegged
#             by two busy loops the node counted 121 of the 240 currents (the rest coalesced
#             or not delivered: not told apart), at rate 10 as at 20, and this test fails.


def _player(bag: Path, domain: int, workdir: Path, *args: str) -> subprocess.Popen:
    log = (workdir / "player.log").open("wb")
    return subprocess.Popen([sys.executable, "-m", "cable_buoy_ros.bags.bag_player", str(bag),
                             *args], env=node_environment(domain), stdin=subprocess.DEVNULL,
                            stdout=log, stderr=subprocess.STDOUT)


def _sim_node(ros, name: str):
    import rclpy
    from rclpy.parameter import Parameter
    node = rclpy.create_node(name, context=ros.context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)])
    ros.executor.add_node(node)
    return node


# minutes at 1 Hz, both buoy_parameters changes inside: the storage's own plumbing (the
# player reading it, the recorder writing it) needs no more than the shorter record
@pytest.mark.parametrize("storage, minutes", [("sqlite3", 2), ("mcap", 4)])
def test_live_node_fed_by_bag_player_matches_offline_replay(storage, minutes, tmp_path, ros,
                                                            ros_domain, launch_node):
    bag = tmp_path / "record"
    played = sum(write_sample_bag(bag, SampleRecordConfig(hours=minutes / 60),
                                  storage=storage)["counts"].values())
    offline_bag = tmp_path / "offline"
    offline = replay_bag(bag, offline_bag, config_from_params_file(PARAMS))
    expected = offline.outputs["/mooring_monitor/equilibrium"]
    assert offline.outcomes["parameters_accepted"] == 2 and expected > 50 * minutes

    node = launch_node(params={"use_sim_time": True, "modes.model": "taut"})
    recorder_node = _sim_node(ros, "test_recorder")
    live_bag = tmp_path / "live"
    recorder = BagRecorder(recorder_node, live_bag, output_topics(), storage=storage)
    try:
        ros.spin_until(recorder.matched, 20.0, "recorder matched to the node's outputs")
        # the node and our recorder run on /clock: both must see it before the first message
        player = _player(bag, ros_domain, tmp_path, "--rate", str(RATE),
                         "--wait-for-subscribers", "20", "--min-clock-subscribers", "2",
                         "--linger", "0.5")
        try:
            ros.spin_until(lambda: player.poll() is not None, 60.0, "bag_player to finish")
        finally:
            if player.poll() is None:
                player.kill()
        log = (tmp_path / "player.log").read_text()
        assert player.returncode == 0, log
        assert f"played {played} messages" in log
        eq = "/mooring_monitor/equilibrium"
        ros.spin_until(lambda: recorder.counts[eq] >= expected, 20.0,
                       f"{expected} analyses from the node")
        ros.spin_for(0.5)
        # the player offered what the node expects: sensor data for current
        infos = ros.node.get_subscriptions_info_by_topic("/current")
        assert any(i.node_name == "mooring_monitor" for i in infos)
    except BaseException:
        recorder.abort()
        raise
    recorder.close()
    assert node.running()

    topics = list(output_topics())
    live = read_topics(live_bag, topics)
    off = read_topics(offline_bag, topics)
    n = compare_analysis_outputs(live, off)
    assert n == expected
    # the recorder's bag timestamps are receive times on the simulated clock: at or after
    # the input's stamp, and close to it
    for (t_live, _), (t_off, _) in zip(live[eq], off[eq]):
        assert 0 <= t_live - t_off < 5e9
    # diagnostics: the same changes of level and message in the same order (published at
    # once by both); the periodic statuses between them depend on when the timer fired
    # (live: the node's start on the simulated clock), so they are not compared.  Live,
    # the node's start-up status comes first.
    live_changes = headline_changes(m for _, m in live["/diagnostics"])
    offline_changes = headline_changes(m for _, m in off["/diagnostics"])
    assert live_changes[0][3] == "no current received yet"
    assert live_changes[1:] == offline_changes
    assert len(live["/diagnostics"]) >= len(offline_changes)


def test_the_recorder_stamps_what_came_before_the_clock_with_the_time_that_followed(tmp_path,
                                                                                     ros):
    """On simulation time a message received before the first /clock (the node's start-up
    status, in the demo) was written at time 0: the bag began in 1970 and lasted 54 years.
    It is written, in order, with the time of the next message."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    recorder = BagRecorder(_sim_node(ros, "test_recorder"), tmp_path / "bag",
                           {"/status_text": "std_msgs/msg/String"})
    text = ros.publisher(String, "/status_text", QoSProfile(depth=10))
    clock = ros.publisher(Clock, "/clock",
                          QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    try:
        ros.spin_until(recorder.matched, 20.0, "recorder matched")
        text.publish(String(data="before the clock"))
        ros.spin_until(lambda: recorder.counts["/status_text"] == 1, 10.0, "first message")
        start = Clock()
        start.clock.sec = 1_717_200_000
        # /clock is best effort: published until the recorder's node has taken it
        ros.spin_until(lambda: clock.publish(start) or
                       recorder.node.get_clock().now().nanoseconds > 0, 20.0, "/clock")
        text.publish(String(data="after"))
        ros.spin_until(lambda: recorder.counts["/status_text"] == 2, 10.0, "second message")
    except BaseException:
        recorder.abort()
        raise
    recorder.close()
    recorded = read_topics(tmp_path / "bag", ["/status_text"])["/status_text"]
    assert [m.data for _, m in recorded] == ["before the clock", "after"]
    assert recorded[0][0] == recorded[1][0] == 1_717_200_000 * 10**9


def test_bag_player_clock_qos_and_clean_ctrl_c(tmp_path, ros, ros_domain):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    bag = tmp_path / "record"
    write_sample_bag(bag, SampleRecordConfig(hours=1.0), storage="mcap")
    clock = ros.subscribe(Clock, "/clock",
                          QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    # the player waits until it has matched this /clock subscription (discovery takes from
    # milliseconds to seconds), then holds /clock at the start for 1 s (the reader side
    # matches the player's publisher at about the same time)
    player = _player(bag, ros_domain, tmp_path, "--rate", "10", "--wait-for-subscribers", "30",
                     "--min-subscribers", "0", "--min-clock-subscribers", "1",
                     "--clock-lead", "1.0")
    start = 1_717_200_000
    try:
        ros.spin_until(lambda: len(clock) > 20 and clock.messages[-1].clock.sec > start, 20.0,
                       "/clock messages past the start")
        stamps = [m.clock.sec + m.clock.nanosec * 1e-9 for m in clock.messages]
        assert stamps[0] == start  # held at the bag's start before the first message
        assert stamps == sorted(stamps) and stamps[-1] > start
        # offered QoS: sensor data on /current, reliable + transient local on parameters
        ros.spin_until(lambda: ros.node.get_publishers_info_by_topic("/buoy_parameters"),
                       10.0, "player's publishers")
        current = ros.node.get_publishers_info_by_topic("/current")[0].qos_profile
        params = ros.node.get_publishers_info_by_topic("/buoy_parameters")[0].qos_profile
        assert current.reliability == ReliabilityPolicy.BEST_EFFORT
        assert params.reliability == ReliabilityPolicy.RELIABLE
        assert params.durability.name == "TRANSIENT_LOCAL"
        player.send_signal(signal.SIGINT)
        code = player.wait(15)
    finally:
        if player.poll() is None:
            player.kill()
    log = (tmp_path / "player.log").read_text()
    assert code == 130, log
    assert "Traceback" not in log


def test_bag_player_bad_bag_exit_2(tmp_path, ros_domain):
    (tmp_path / "empty").mkdir()
    player = _player(tmp_path / "empty", ros_domain, tmp_path)
    assert player.wait(30) == 2
    log = (tmp_path / "player.log").read_text()
    assert "bag_player: error:" in log and "metadata.yaml" in log
    assert "Traceback" not in log


def test_demo_runs_the_live_pipeline(tmp_path, ros_domain):
    bag = tmp_path / "record"
    write_sample_bag(bag, SampleRecordConfig(hours=3 / 60), storage="mcap")
    out = tmp_path / "demo"
    result = run_cli("demo", "--bag", bag, "--rate", "30", "--out-dir", out,
                     env=node_environment(ros_domain), timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "updates" in result.stdout and "tension at buoy" in result.stdout
    assert "VIV warning" in result.stdout
    png = out / "monitor_outputs.png"
    assert png.read_bytes().startswith(b"\x89PNG")
    recorded = read_topics(out / "monitor_outputs", list(ANALYSIS_TOPICS))
    assert len(recorded["/mooring_monitor/equilibrium"]) > 100
    assert sorted(p.name for p in out.iterdir()) == [
        "bag_player.log", "monitor_outputs", "monitor_outputs.png", "mooring_monitor.log"]
