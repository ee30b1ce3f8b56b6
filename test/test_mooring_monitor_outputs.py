"""mooring_monitor outputs over DDS: content, latching, stamps, frame, sim time.

The node runs as a real subprocess with config/table1.yaml; expected values are
computed here with the physics core from the same file and the same current.
"""

from __future__ import annotations

import math
import signal

import numpy as np
import pytest

import rclpy_messages as messages
from cable_buoy_ros.monitor.cdr import EQUILIBRIUM_FIELDS, equilibrium_from_message, \
    equilibrium_stamp_ns
from cable_buoy_ros.monitor.params_file import load_params_file
from cable_buoy_ros.physics import PARAMETER_SPECS, analyze, settings_from_mapping, \
    system_from_mapping
from conftest import PARAMS_FILE, level_of, status_of, values_of

S = 1_000_000_000
OUTPUTS = ("in_plane", "out_of_plane", "equilibrium", "cable_shape", "markers", "diagnostics")


def table1(**changes):
    """(system, settings) of config/table1.yaml with ``changes`` (dotted names) applied."""
    mapping = {k: v for k, v in load_params_file(PARAMS_FILE).items() if k in PARAMETER_SPECS}
    mapping.update(changes)
    return system_from_mapping(mapping), settings_from_mapping(mapping)


def expected_analysis(east, north, **changes):
    system, settings = table1(**changes)
    return analyze(system, east, north, settings)


def test_frequencies_match_physics_and_late_joiners_get_every_output(monitor_io, launch_node):
    launch_node(params={"fast_path": False})     # compared with analyze() bit for bit
    stamp = 1_700_000_000 * S + 123_456_789
    monitor_io.send_current(0.3, 0.4, stamp)
    outputs = monitor_io.wait_outputs(stamp)
    expected = expected_analysis(0.3, 0.4)
    in_plane, out_of_plane = outputs["in_plane"], outputs["out_of_plane"]
    np.testing.assert_allclose(in_plane.data, expected.in_plane_hz, rtol=1e-12, atol=0)
    np.testing.assert_allclose(out_of_plane.data, expected.out_of_plane_hz, rtol=1e-12, atol=0)
    assert in_plane.layout.dim[0].label == "in_plane_hz"
    assert out_of_plane.layout.dim[0].label == "out_of_plane_hz"
    assert in_plane.layout.dim[0].size == len(expected.in_plane_hz) == 6
    assert list(in_plane.data) == sorted(in_plane.data)
    status = monitor_io.wait_analysis_status(stamp)
    assert status.hardware_id == "mooring" and status.name == "/mooring_monitor: cable-buoy analysis"

    # late joiners (new subscriptions, transient local) get the same latest messages
    for name in OUTPUTS:
        latched = monitor_io.late_join(name)
        live = monitor_io.inbox[name].latest
        if name in ("in_plane", "out_of_plane", "equilibrium"):
            assert list(latched.data) == list(live.data), name
        elif name == "cable_shape":
            assert len(latched.poses) == len(live.poses) and latched.header == live.header
        elif name == "markers":
            assert [m.ns for m in latched.markers] == [m.ns for m in live.markers]
        else:
            assert latched.status[0].values == live.status[0].values


def test_equilibrium_path_and_markers_content(monitor_io, launch_node):
    launch_node()
    stamp = 42 * S + 7
    east, north = -0.5, 0.5
    monitor_io.send_current(east, north, stamp)
    outputs = monitor_io.wait_outputs(stamp)
    eq_msg = outputs["equilibrium"]
    expected = expected_analysis(east, north)
    system, _ = table1()

    # equilibrium: fixed, labelled layout with the values of the same analysis
    assert eq_msg.layout.dim[0].label == ",".join(EQUILIBRIUM_FIELDS)
    assert eq_msg.layout.dim[0].size == len(EQUILIBRIUM_FIELDS) == len(eq_msg.data)
    assert tuple(eq_msg.data) == messages.equilibrium_values(expected, stamp)
    values = equilibrium_from_message(eq_msg)
    speed = math.hypot(east, north)
    assert values["speed"] == pytest.approx(speed, rel=1e-15)
    assert values["heading"] == pytest.approx(math.atan2(north, east), rel=1e-15)
    # buoy force balance: P^L = sqrt((B - W)^2 + H^2), tan(theta^L) = (B - W) / H
    drag = system.buoy_drag(speed)
    assert values["tension_buoy"] == pytest.approx(math.hypot(system.net_buoyancy, drag), rel=1e-9)
    assert values["angle_buoy"] == pytest.approx(math.atan2(system.net_buoyancy, drag), rel=1e-9)
    # the cable weighs in water: less tension at the anchor than at the buoy
    assert values["tension_anchor"] < values["tension_buoy"]
    # the buoy is pushed downstream (north-west here) and stays below the cable length
    assert math.atan2(values["buoy_north"], values["buoy_east"]) == \
        pytest.approx(math.atan2(north, east))
    assert 0 < values["buoy_up"] < system.cable.length * 1.01
    # the rest from their definitions, on Table 1's inputs
    assert values["bearing"] == pytest.approx(315.0, rel=1e-12)   # flowing to the north-west
    wet_weight = (system.cable.density - system.water_density) * system.gravity \
        * math.pi / 4 * system.cable.diameter**2 * system.cable.length         # m_e g L
    net = (system.water_density * system.buoy.volume - system.buoy.mass) * system.gravity
    assert values["weight_ratio"] == pytest.approx(net / wet_weight, rel=1e-12)
    assert values["cable_weight_fraction"] == pytest.approx(wet_weight / net, rel=1e-12)
    assert values["strain"] == pytest.approx(
        values["tension_buoy"] / system.cable.axial_stiffness, rel=1e-12)
    load = np.array([values[f"anchor_load_{axis}"] for axis in ("east", "north", "up")])
    assert np.linalg.norm(load) == pytest.approx(values["tension_anchor"], rel=1e-12)
    assert math.atan2(load[2], math.hypot(load[0], load[1])) == \
        pytest.approx(values["angle_anchor"], rel=1e-12)
    assert math.atan2(load[1], load[0]) == pytest.approx(math.atan2(north, east), rel=1e-12)
    assert values["closed_form_valid"] in (0.0, 1.0)
    assert (values["closed_form_valid"] == 1.0) == (
        values["closed_form_angle_deviation"] <= 0.02
        and values["closed_form_tension_deviation"] <= 0.004 and values["weight_ratio"] > 2)

    # path: anchor frame, input stamp, the shape from the anchor (origin) to the buoy
    path = outputs["cable_shape"]
    assert path.header.frame_id == "anchor"
    assert (path.header.stamp.sec, path.header.stamp.nanosec) == (42, 7)
    points = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                       for p in path.poses])
    np.testing.assert_allclose(points, expected.shape_enu, rtol=0, atol=1e-12)
    np.testing.assert_allclose(points[0], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(points[-1], expected.buoy_position_enu, atol=1e-12)
    assert all(p.header.frame_id == "anchor" for p in path.poses)

    # markers: cable line coloured by tension, buoy sphere of its diameter at the buoy
    markers = {m.ns: m for m in outputs["markers"].markers}
    cable, buoy = markers["cable"], markers["buoy"]
    assert cable.type == cable.LINE_STRIP and buoy.type == buoy.SPHERE
    assert cable.header.frame_id == buoy.header.frame_id == "anchor"
    assert (cable.header.stamp.sec, cable.header.stamp.nanosec) == (42, 7)
    assert len(cable.points) == len(cable.colors) == len(expected.shape_enu)
    tension = np.asarray(expected.equilibrium.tension)
    reds = np.array([c.r for c in cable.colors])
    assert np.argmax(reds) == np.argmax(tension) and np.argmin(reds) == np.argmin(tension)
    assert buoy.scale.x == buoy.scale.y == buoy.scale.z == system.buoy.diameter
    np.testing.assert_allclose([buoy.pose.position.x, buoy.pose.position.y, buoy.pose.position.z],
                               expected.buoy_position_enu, atol=1e-12)


def test_frame_id_parameter_at_start_and_at_run_time(ros, monitor_io, launch_node):
    launch_node(params={"frame_id": "mooring_7"})
    monitor_io.send_current(0.2, 0.0, 5 * S)
    assert monitor_io.wait_outputs(5 * S)["cable_shape"].header.frame_id == "mooring_7"
    monitor_io.inbox["cable_shape"].clear()
    [result] = ros.set_parameters({"frame_id": "mooring_8"})
    assert result.successful
    # the latest outputs are republished in the new frame, with the same input stamp
    path = ros.spin_until(lambda: monitor_io.inbox["cable_shape"].latest, 10, "republished path")
    assert path.header.frame_id == "mooring_8" and path.header.stamp.sec == 5
    assert all(m.header.frame_id == "mooring_8" for m in monitor_io.late_join("markers").markers)
    [result] = ros.set_parameters({"frame_id": "two words"})
    assert not result.successful and "frame_id" in result.reason


def test_unstamped_current_uses_the_node_clock(monitor_io, launch_node, ros):
    node = launch_node()
    before = ros.node.get_clock().now().nanoseconds
    monitor_io.send_current(0.25, 0.0, 0)
    values = ros.spin_until(
        lambda: monitor_io.inbox["equilibrium"].latest and
        equilibrium_from_message(monitor_io.inbox["equilibrium"].latest), 10, "equilibrium")
    after = ros.node.get_clock().now().nanoseconds
    assert before - S // 2 <= equilibrium_stamp_ns(values) <= after + S // 2
    assert node.running()


def test_use_sim_time(ros, monitor_io, launch_node):
    """Stamps come from the inputs (or the sim clock if unstamped); staleness runs on /clock."""
    from rosgraph_msgs.msg import Clock
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    launch_node(params={"use_sim_time": True, "stale_timeout": 1.0})
    clock_pub = ros.publisher(Clock, "/clock", QoSProfile(depth=1,
                                                          reliability=ReliabilityPolicy.RELIABLE))
    ros.wait_for_subscribers(clock_pub)

    def set_clock(seconds: float) -> None:
        sec, frac = divmod(seconds, 1.0)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = int(sec), int(round(frac * S))
        clock_pub.publish(msg)

    # an unstamped current is stamped with the node clock = the sim time
    sim = 1000.0
    attempt = [0]

    def analysed_at_sim_time():
        set_clock(sim)
        attempt[0] += 1
        monitor_io.send_current(0.2 + 0.01 * attempt[0], 0.0, 0)
        ros.spin_for(0.05)
        latest = monitor_io.inbox["equilibrium"].latest
        return latest is not None and \
            equilibrium_stamp_ns(equilibrium_from_message(latest)) == int(sim) * S

    ros.spin_until(analysed_at_sim_time, 15, "an analysis stamped with the sim time")
    # diagnostics run on the sim clock too: a change of level (a rejected current) is
    # published at once, stamped with it (the clock stands still, so no timer tick comes)
    monitor_io.send_current(math.nan, 0.0, 0)

    def rejected_at_sim_time():
        return next((m for m in reversed(monitor_io.inbox["diagnostics"].messages)
                     if m.header.stamp.sec == 1000 and status_of(m) is not None
                     and "current rejected" in status_of(m).message), None)
    diag = ros.spin_until(rejected_at_sim_time, 10, "diagnostics stamped with the sim time")
    assert level_of(status_of(diag)) == 2

    # a stamped current keeps its own stamp
    monitor_io.send_current(0.6, 0.0, 42 * S)
    monitor_io.wait_equilibrium(42 * S)

    # wall time passing does not make it stale while the sim clock stands still: a
    # rejected current (a change of level, published at once) shows ERROR, not STALE
    ros.spin_for(1.5)                      # > stale_timeout of wall time
    monitor_io.send_current(math.nan, 0.0, 43 * S)
    status = monitor_io.wait_status(lambda s: "current rejected" in s.message, 10,
                                    "status of the rejected current")
    assert level_of(status) == 2, status.message

    # advancing the sim clock past the timeout does
    for step in range(1, 30):
        set_clock(sim + 0.5 * step)
        ros.spin_for(0.05)
        statuses = monitor_io.statuses()
        if statuses and level_of(statuses[-1]) == 3:
            break
    status = monitor_io.statuses()[-1]
    assert level_of(status) == 3 and "no current for" in status.message


def test_use_sim_time_switched_on_at_run_time(ros, monitor_io, launch_node):
    """``ros2 param set use_sim_time true`` on a running node: the last current's age
    counts on the sim clock from the switch (it was the sim time minus a wall-clock
    reception, -1.8e9 s: never STALE)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    launch_node(params={"stale_timeout": 5.0, "fast_path": False})
    monitor_io.send_current(0.5, 0.0, 1 * S)
    monitor_io.wait_outputs(1 * S)
    [result] = ros.set_parameters({"use_sim_time": True})
    assert result.successful
    clock_pub = ros.publisher(Clock, "/clock", QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE))
    ros.wait_for_subscribers(clock_pub)

    sim = [100 * S]

    def stale_on_the_sim_clock():
        sim[0] += S // 10
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(sim[0], S)
        clock_pub.publish(clock)
        ros.spin_for(0.05)
        statuses = monitor_io.statuses()
        return statuses and level_of(statuses[-1]) == 3 and statuses[-1]

    status = ros.spin_until(stale_on_the_sim_clock, 15, "STALE on the sim clock")
    age = float(values_of(status)["current age [s]"])
    assert 5.0 < age <= sim[0] / S, age
    assert f"no current for {age:.1f} s" in status.message


def test_a_restarted_node_answers_from_the_table_it_kept(monitor_io, launch_node, tmp_path):
    """``table_store``: the pieces a node built are kept on disk; the same node restarted
    loads them instead of building them (preparation takes no piece) and answers from
    them from its second current on."""
    # taut: the node's table serves every model alike, and taut's pieces build fastest
    model = {"modes.model": "taut", "table_store": str(tmp_path / "tables")}
    first = launch_node(params=model)
    monitor_io.send_current(0.55, 0.0, 1 * S)
    monitor_io.wait_outputs(1 * S)
    monitor_io.wait_status(
        lambda s: values_of(s).get("fast path pieces", "").startswith("3 of ")
        and "preparing" not in values_of(s)["fast path pieces"],
        timeout=60.0, message="the fast path's three pieces around 0.55 m/s")
    assert first.stop(signal.SIGINT) == 0
    assert len(list((tmp_path / "tables").glob("*.npz"))) == 1
    monitor_io.inbox["diagnostics"].messages.clear()        # the first node's statuses
    launch_node(params=model)
    for index, (east, north) in enumerate([(0.5, 0.2), (0.58, -0.1)], start=10):
        monitor_io.send_current(east, north, index * S)
        outputs = monitor_io.wait_outputs(index * S)
        expected = expected_analysis(east, north, **{"modes.model": "taut"})
        np.testing.assert_allclose(outputs["in_plane"].data, expected.in_plane_hz, rtol=1e-9)
        if index == 10:        # the first is direct; the table is loaded meanwhile
            monitor_io.wait_status(
                lambda s: values_of(s).get("fast path pieces", "").startswith("3 of ")
                and "preparing" not in values_of(s)["fast path pieces"],
                timeout=20.0, message="the kept pieces loaded")
    status = monitor_io.wait_status(
        lambda s: values_of(s).get("fast path answers") == "1/2", timeout=10.0,
        message="the second answer from the kept table")
    assert values_of(status)["fast path tables kept in"] == str(tmp_path / "tables")


def test_the_node_answers_from_its_fast_path_once_prepared(monitor_io, launch_node):
    """The first current of a speed is computed directly while the preparing thread builds
    its piece (and one either side); later currents there come from the table, within
    1e-9 of the direct computation, with the same shedding verdicts."""
    model = {"modes.model": "variable_tension"}
    launch_node(params=model)
    monitor_io.send_current(0.55, 0.0, 1 * S)
    monitor_io.wait_outputs(1 * S)
    status = monitor_io.wait_status(
        lambda s: values_of(s).get("fast path pieces", "").startswith("3 of "),
        timeout=60.0, message="the fast path's three pieces around 0.55 m/s")
    assert values_of(status)["fast path answers"] == "0/1"
    for index, (east, north) in enumerate([(0.5, 0.2), (0.58, -0.1), (0.62, 0.05)], start=2):
        monitor_io.send_current(east, north, index * S)
        outputs = monitor_io.wait_outputs(index * S)
        expected = expected_analysis(east, north, **model)
        np.testing.assert_allclose(outputs["in_plane"].data, expected.in_plane_hz, rtol=1e-9)
        np.testing.assert_allclose(outputs["out_of_plane"].data, expected.out_of_plane_hz,
                                   rtol=1e-9)
    status = monitor_io.wait_status(
        lambda s: values_of(s).get("fast path answers") == "3/4", timeout=10.0,
        message="three fast answers of four")
    assert level_of(status) in (0, 1)
