"""mooring_monitor parameters over DDS: the real parameter services and ``buoy_parameters``.

Run-time sets go through ``/mooring_monitor/set_parameters`` (what ``ros2
param set`` calls) and ``set_parameters_atomically``; expected outputs are the
physics core's for config/table1.yaml with the same changes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cable_buoy_ros.monitor.params_file import MAX_YAML_BYTES
from cable_buoy_ros.physics import PARAMETER_SPECS, BuoyParameters, SystemParameters, analyze
from conftest import (level_of, parameter_value, table1, values_of,
                      volume_for_weight_ratio)

S = 1_000_000_000
ERROR = 2




def assert_outputs_equal(outputs, east, north, **changes):
    system, settings = table1(**changes)
    expected = analyze(system, east, north, settings)
    np.testing.assert_allclose(outputs["in_plane"].data, expected.in_plane_hz, rtol=1e-12, atol=0)
    np.testing.assert_allclose(outputs["out_of_plane"].data, expected.out_of_plane_hz,
                               rtol=1e-12, atol=0)


def start(monitor_io, launch_node, east=0.4, north=0.1, stamp=10 * S, **launch):
    # the direct computation: these tests compare the node with analyze() bit for bit
    launch.setdefault("params", {}).setdefault("fast_path", False)
    launch_node(**launch)
    monitor_io.send_current(east, north, stamp)
    return monitor_io.wait_outputs(stamp)


# ------------------------------------------------------- parameter service
def test_parameter_service_set_is_applied(ros, monitor_io, launch_node):
    start(monitor_io, launch_node)
    n = monitor_io.count()
    [result] = ros.set_parameters({"modes.count": 4})
    assert result.successful, result.reason
    outputs = monitor_io.wait_outputs(10 * S, newer_than=n)
    assert len(outputs["in_plane"].data) == 4
    assert_outputs_equal(outputs, 0.4, 0.1, **{"modes.count": 4})

    # an integer where a float is meant is accepted (ros2 param set ... cable.length 45)
    n = monitor_io.count()
    [result] = ros.set_parameters({"cable.length": 45})
    assert result.successful, result.reason
    outputs = monitor_io.wait_outputs(10 * S, newer_than=n)
    assert_outputs_equal(outputs, 0.4, 0.1, **{"modes.count": 4, "cable.length": 45.0})
    value = ros.get_parameters(["cable.length"])["cable.length"]
    assert value.type == 3 and value.double_value == 45.0      # PARAMETER_DOUBLE

    # several values at once: one atomic update, one re-analysis
    n = monitor_io.count()
    result = ros.set_parameters({"buoy.mass": 55.0, "modes.model": "variable_tension"},
                                atomically=True)
    assert result.successful, result.reason
    outputs = monitor_io.wait_outputs(10 * S, newer_than=n)
    assert_outputs_equal(outputs, 0.4, 0.1, **{"modes.count": 4, "cable.length": 45.0,
                                               "buoy.mass": 55.0,
                                               "modes.model": "variable_tension"})
    assert monitor_io.count() == n + 1


def test_parameter_descriptors_carry_units_and_ranges(ros, launch_node):
    from rcl_interfaces.srv import DescribeParameters

    launch_node()
    names = ["cable.length", "modes.count", "modes.model", "current.deadband", "stale_timeout",
             "viv.warn_multi_mode", "frame_id"]
    response = ros.call(DescribeParameters, "/mooring_monitor/describe_parameters",
                        DescribeParameters.Request(names=names))
    d = dict(zip(names, response.descriptors))
    length = PARAMETER_SPECS["cable.length"]
    assert "[m]" in d["cable.length"].description and length.description in \
        d["cable.length"].description
    assert d["cable.length"].floating_point_range[0].from_value == length.minimum
    assert d["cable.length"].floating_point_range[0].to_value == length.maximum
    assert d["modes.count"].integer_range[0].from_value == PARAMETER_SPECS["modes.count"].minimum
    assert "taut" in d["modes.model"].additional_constraints
    assert "[m/s]" in d["current.deadband"].description
    assert "[s]" in d["stale_timeout"].description
    assert d["viv.warn_multi_mode"].type == 1        # PARAMETER_BOOL
    assert d["frame_id"].type == 4                   # PARAMETER_STRING


def test_parameter_service_rejections_change_nothing(ros, monitor_io, launch_node):
    node = launch_node(params={"fast_path": False})
    monitor_io.send_current(0.4, 0.1, 10 * S)
    outputs = monitor_io.wait_outputs(10 * S)
    n = monitor_io.count()
    cases = [
        ({"cable.length": -1.0}, "range"),                 # descriptor range
        ({"cable.axial_stiffness": 0.0}, "must be > 0"),   # exclusive minimum: physics reason
        ({"cable.length": "long"}, "type"),
        ({"gravity": math.nan}, "value: nan"),           # the descriptor range: NaN is out
        ({"modes.model": "exact"}, "modes.model"),
        ({"modes.count": 0}, "range"),
        ({"buoy.volume": volume_for_weight_ratio(0.9)}, "R_w"),   # no taut equilibrium at all
        ({"stale_timeout": 0.0}, "stale_timeout"),
        ({"current.deadband": -0.1}, "range"),
        ({"cable.lenght": 40.0}, "undeclared"),
    ]
    for values, reason in cases:
        [result] = ros.set_parameters(values)
        assert not result.successful, values
        assert reason in result.reason, (values, result.reason)
    # all or nothing: a good value next to a bad one is not applied either
    result = ros.set_parameters({"buoy.mass": 60.0, "cable.length": 0.0}, atomically=True)
    assert not result.successful and "cable.length" in result.reason
    # each rejection is logged once with the spec's reason, also those rclpy's descriptor
    # check makes before the node's own (once not logged at all); not the undeclared name
    logged = ros.spin_until(lambda: node.output().count("parameter set rejected") >= 10 and
                            node.output(), 10, "the rejections logged")
    assert logged.count("parameter set rejected") == 10, logged
    for reason in ("cable.length = -1.0 is out of range", "cable.axial_stiffness = 0.0",
                   "modes.count = 0 is out of range", "gravity = nan is not finite",
                   "cable.length = 0.0 is out of range"):
        assert reason in logged, reason

    current = ros.get_parameters(["cable.length", "gravity", "buoy.mass", "buoy.volume",
                                  "modes.model", "modes.count", "stale_timeout"])
    system, settings = table1()
    assert parameter_value(current["cable.length"]) == system.cable.length
    assert parameter_value(current["gravity"]) == system.gravity
    assert parameter_value(current["buoy.mass"]) == system.buoy.mass
    assert parameter_value(current["buoy.volume"]) == system.buoy.volume
    assert parameter_value(current["modes.model"]) == settings.model
    assert parameter_value(current["modes.count"]) == settings.mode_count
    # no re-analysis happened and the latched outputs are the original ones
    assert monitor_io.count() == n
    assert list(monitor_io.late_join("in_plane").data) == list(outputs["in_plane"].data)
    assert list(monitor_io.late_join("equilibrium").data) == list(outputs["equilibrium"].data)


# ----------------------------------------------------------- buoy_parameters
def test_buoy_parameters_yaml_is_applied_and_mirrored(ros, monitor_io, launch_node):
    start(monitor_io, launch_node)
    n = monitor_io.count()
    monitor_io.send_parameters("buoy.mass: 60\ncable.length: 42\nmodes.count: 5\n")  # ints
    outputs = monitor_io.wait_outputs(10 * S, newer_than=n)
    changes = {"buoy.mass": 60.0, "cable.length": 42.0, "modes.count": 5}
    assert_outputs_equal(outputs, 0.4, 0.1, **changes)
    assert monitor_io.count() == n + 1       # one atomic update, one re-analysis
    mirrored = ros.get_parameters(list(changes))
    assert {k: parameter_value(v) for k, v in mirrored.items()} == changes
    assert mirrored["buoy.mass"].type == 3   # stored as a double
    status = monitor_io.wait_status(lambda s: values_of(s).get("mode count") == "5")
    assert level_of(status) < ERROR


OVERSIZED = "buoy.mass: 60\n" + "# padding\n" * (MAX_YAML_BYTES // 10 + 1)


@pytest.mark.parametrize("text, reason", [
    ("cable.lenght: 40.0", "unknown parameter"),
    ("buoy.mass: heavy", "must be a number"),
    ("buoy.mass: -5.0", "out of range"),
    ("buoy.mass: .nan", "not finite"),
    ("buoy.mass: [60", "malformed YAML"),
    (OVERSIZED, "exceeds the limit"),
    ("- buoy.mass\n- 60", "must be a mapping"),
    ("buoy.mass: 60.0\ncable.length: -1.0", "cable.length"),      # all or nothing
    ("buoy.volume: 0.05", "R_w"),          # R_w < 1 (asserted in the start-up test below)
], ids=["unknown-key", "wrong-type", "out-of-range", "nan", "malformed", "oversized",
        "not-a-mapping", "partly-valid", "infeasible"])
def test_buoy_parameters_yaml_rejected(ros, monitor_io, launch_node, text, reason):
    outputs = start(monitor_io, launch_node)
    n = monitor_io.count()
    monitor_io.send_parameters(text)
    status = monitor_io.wait_status(lambda s: level_of(s) == ERROR, 10, "ERROR diagnostic")
    assert "buoy_parameters rejected" in status.message and reason in status.message, \
        status.message
    assert reason in values_of(status)["last parameter error"]
    # previous outputs unchanged: no new analysis, the latched ones are the old ones
    assert monitor_io.count() == n
    for name in ("in_plane", "out_of_plane", "equilibrium"):
        assert list(monitor_io.late_join(name).data) == list(outputs[name].data), name
    values = ros.get_parameters(["buoy.mass", "cable.length"])
    assert parameter_value(values["buoy.mass"]) == 50.0
    assert parameter_value(values["cable.length"]) == 40.0
    # the next accepted update clears the ERROR
    monitor_io.send_parameters("buoy.mass: 50.0")
    status = monitor_io.wait_status(lambda s: level_of(s) < ERROR, 10, "ERROR cleared")
    assert values_of(status)["last parameter error"] == "none"


def test_hostile_buoy_parameters_leave_the_node_running(ros, monitor_io, launch_node):
    """Messages of a few bytes to a few kB that once killed the node (an exception other
    than ParameterError escaping the callback) or blocked it for seconds and 4 GiB (the
    rejection describing nested aliases): each is rejected with its reason, the last
    good outputs and parameters stay, and the node exits cleanly (launch_node checks)."""
    outputs = start(monitor_io, launch_node)
    n = monitor_io.count()
    nested_aliases = "l0: &l0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]\n" for k in range(1, 5)) + \
        "buoy.mass: *l4"       # five levels: a loader taking aliases fails on the reason
    for rejected, (text, reason) in enumerate([
            ("{buoy.mass: !!float abc}", "a value cannot be read"),
            ("buoy.mass: !!bool maybe", "a value cannot be read (KeyError"),
            ("{buoy.mass: " + "9" * 400 + "}", "an integer of about 400 digits"),
            ("{buoy.mass: " + "9" * 5000 + "}", "a value cannot be read"),
            ("{buoy.mass: " + "[" * 1000 + "]" * 1000 + "}", "nested too deeply"),
            (nested_aliases, "aliases"),
            ("{stale_timeout: 5.0}", "stale_timeout is a node option")], start=1):
        monitor_io.send_parameters(text)
        status = monitor_io.wait_status(
            lambda s: values_of(s)["parameters rejected"] == str(rejected), 10,
            f"the rejection of {text[:30]!r}")
        assert level_of(status) == ERROR and reason in status.message, status.message
    assert monitor_io.count() == n
    for name in ("in_plane", "out_of_plane", "equilibrium"):
        assert list(monitor_io.late_join(name).data) == list(outputs[name].data), name
    assert parameter_value(ros.get_parameters(["buoy.mass"])["buoy.mass"]) == 50.0


# -------------------------------------------------------------- start-up
def test_integer_for_a_float_and_a_float_for_an_integer_are_accepted(ros, launch_node):
    launch_node(params={"cable.length": 45, "modes.count": 4.0})
    values = ros.get_parameters(["cable.length", "modes.count"])
    assert values["cable.length"].type == 3 and values["cable.length"].double_value == 45.0
    assert values["modes.count"].type == 2 and values["modes.count"].integer_value == 4


def test_unknown_parameter_is_a_fatal_start_up_error_naming_the_nearest(launch_node):
    node = launch_node(params={"cable.lenght": 41.0}, wait=False)
    assert node.wait(30) == 1
    fatal = [line for line in node.output().splitlines() if "FATAL" in line]
    assert len(fatal) == 1 and "cable.lenght (did you mean cable.length?)" in fatal[0]
    assert "Traceback" not in node.output()


@pytest.mark.parametrize("params, reason", [
    ({"buoy.volume": 0.05}, "R_w"),
    ({"cable.length": -1.0}, "cable.length"),
    ({"cable.axial_stiffness": 0.0}, "cable.axial_stiffness"),
    ({"modes.model": "exact"}, "modes.model"),
], ids=["infeasible", "descriptor-range", "exclusive-minimum", "bad-choice"])
def test_invalid_start_configuration_exits_with_one_fatal_line(launch_node, params, reason):
    assert SystemParameters(buoy=BuoyParameters(volume=0.05)).weight_ratio < 1   # infeasible
    node = launch_node(params=params, wait=False)
    assert node.wait(30) == 1
    output = node.output()
    fatal = [line for line in output.splitlines() if "FATAL" in line]
    assert len(fatal) == 1 and reason in fatal[0], output
    assert "Traceback" not in output
