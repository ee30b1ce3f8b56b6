"""mooring_monitor input failures and states over DDS: rejected currents, infeasible
systems, STALE, deadband, VIV warning with hysteresis.

Currents that cause lock-in, clear or infeasibility are chosen here with the
physics core, not hard-coded.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import TwistStamped

from cable_buoy_ros.monitor.monitor import DEFAULT_VIV_CLEAR_AFTER, DEFAULT_VIV_MARGIN
from cable_buoy_ros.physics import InfeasibleSystemError, analyze, track_modes
from conftest import level_of, table1, values_of, volume_for_weight_ratio

S = 1_000_000_000
OK, WARN, ERROR, STALE = 0, 1, 2, 3




def test_invalid_currents_are_rejected_and_outputs_kept(ros, monitor_io, launch_node):
    launch_node()
    monitor_io.send_current(0.5, 0.0, 1 * S)
    outputs = monitor_io.wait_outputs(1 * S)
    stamp = 1
    cases = [(math.nan, 0.0, "not finite"), (0.0, math.inf, "not finite"),
             (-math.inf, math.nan, "not finite"),
             (8.0, 8.0, "must be <= 10 m/s"), (0.0, -10.5, "must be <= 10 m/s")]
    for rejected, (east, north, reason) in enumerate(cases, start=1):
        n = monitor_io.count()
        stamp += 1
        monitor_io.send_current(east, north, stamp * S)
        status = monitor_io.wait_status(
            lambda s: values_of(s)["currents rejected"] == str(rejected), 10,
            f"the status after current ({east}, {north})")
        assert level_of(status) == ERROR and "current rejected" in status.message
        assert reason in status.message, status.message
        assert monitor_io.count() == n
        assert list(monitor_io.late_join("equilibrium").data) == \
            list(outputs["equilibrium"].data)
        # a valid current clears the error and is analysed
        stamp += 1
        monitor_io.send_current(0.5 + 0.01 * stamp, 0.0, stamp * S)
        monitor_io.wait_outputs(stamp * S)
        status = monitor_io.wait_analysis_status(stamp * S)
        assert level_of(status) < ERROR and values_of(status)["last current error"] == "none"
        outputs = {"equilibrium": monitor_io.inbox["equilibrium"].latest}
    # legal fields (nanosec is a uint32) one nanosecond past the last builtin Time: its
    # outputs could not carry it, and encoding them once killed the node
    msg = TwistStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 2**31 - 1, S
    msg.twist.linear.x = 0.7
    monitor_io.current_pub.publish(msg)
    status = monitor_io.wait_status(
        lambda s: values_of(s)["currents rejected"] == str(len(cases) + 1), 10,
        "the status after the current stamped past builtin Time")
    assert level_of(status) == ERROR and "builtin_interfaces/Time" in status.message
    assert list(monitor_io.late_join("equilibrium").data) == list(outputs["equilibrium"].data)


def test_infeasible_system_is_an_error_with_last_good_outputs_kept(ros, monitor_io, launch_node):
    weak = volume_for_weight_ratio(1.3)
    system, settings = table1(**{"buoy.volume": weak})
    infeasible = None
    for speed in np.arange(0.1, 10.0, 0.1):
        try:
            analyze(system, float(speed), 0.0, settings)
        except InfeasibleSystemError:
            infeasible = round(float(speed), 3)
            break
    assert infeasible is not None
    launch_node(params={"buoy.volume": weak, "fast_path": False})   # compared bit for bit
    monitor_io.send_current(0.1, 0.0, 1 * S)
    outputs = monitor_io.wait_outputs(1 * S)
    n = monitor_io.count()

    monitor_io.send_current(infeasible, 0.0, 2 * S)
    status = monitor_io.wait_status(lambda s: level_of(s) == ERROR, 10, "ERROR (infeasible)")
    assert "analysis failed" in status.message and "seabed" in status.message, status.message
    assert monitor_io.count() == n
    for name in ("in_plane", "equilibrium"):
        assert list(monitor_io.late_join(name).data) == list(outputs[name].data)

    # a bigger buoy makes the same current feasible: re-analysed at once, ERROR cleared
    [result] = ros.set_parameters({"buoy.volume": volume_for_weight_ratio(5.0)})
    assert result.successful, result.reason
    new = monitor_io.wait_outputs(2 * S, newer_than=n)
    strong, settings = table1(**{"buoy.volume": volume_for_weight_ratio(5.0)})
    np.testing.assert_allclose(new["in_plane"].data,
                               analyze(strong, infeasible, 0.0, settings).in_plane_hz, rtol=1e-12)
    status = monitor_io.wait_status(lambda s: level_of(s) < ERROR, 10, "ERROR cleared")
    assert values_of(status)["last analysis error"] == "none"


def test_stale_without_current(ros, monitor_io, launch_node):
    launch_node(params={"stale_timeout": 0.5})
    status = monitor_io.wait_status(lambda s: True)
    assert level_of(status) == STALE and "no current received yet" in status.message
    monitor_io.send_current(0.3, 0.0, 1 * S)
    status = monitor_io.wait_analysis_status(1 * S)
    assert level_of(status) != STALE
    status = monitor_io.wait_status(lambda s: level_of(s) == STALE and
                                    "no current for" in s.message, 5, "STALE after 0.5 s")
    assert float(values_of(status)["current age [s]"]) > 0.5
    # the outputs stay latched while stale
    assert monitor_io.late_join("equilibrium") is not None
    # a new current ends it
    monitor_io.send_current(0.4, 0.0, 2 * S)
    assert level_of(monitor_io.wait_analysis_status(2 * S)) != STALE


def test_deadband(ros, monitor_io, launch_node):
    deadband = 0.01
    launch_node(params={"current.deadband": deadband})
    monitor_io.send_current(0.5, 0.0, 1 * S)
    monitor_io.wait_outputs(1 * S)
    n = monitor_io.count()
    # within the deadband: no re-analysis (the 1 Hz status counts the skip)
    monitor_io.send_current(0.5 + 0.4 * deadband, 0.3 * deadband, 2 * S)
    status = monitor_io.wait_status(lambda s: values_of(s)["deadband skipped"] == "1", 5,
                                    "a deadband skip")
    assert values_of(status)["analysis stamp [s]"] == f"{1.0:.9f}"
    assert monitor_io.count() == n
    # beyond it (measured from the analysed current): analysed
    monitor_io.send_current(0.5 + 1.5 * deadband, 0.0, 3 * S)
    monitor_io.wait_outputs(3 * S)
    # deadband 0 at run time: any change is analysed
    [result] = ros.set_parameters({"current.deadband": 0.0})
    assert result.successful
    monitor_io.send_current(0.5 + 1.5 * deadband + 1e-6, 0.0, 4 * S)
    monitor_io.wait_outputs(4 * S)


def _buoy_lock_in_speeds(system, settings):
    """(lock, hold, quiet) speeds from a fine scan with the physics core.

    lock: the buoy locks in (and nothing else does); hold: after that lock-in,
    no lock-in anywhere but a raised (source, direction) still has the mode that
    locked in inside the widened band (the same physical mode: its identity by
    track_modes from the lock's shapes); quiet: neither.
    """
    # fine enough to land in the hold window (between the band and the widened band)
    speeds = [round(v, 4) for v in np.arange(0.02, 1.0, 0.0025)]
    analyses = {v: analyze(system, v, 0.0, settings) for v in speeds}
    wide = settings.band * (1.0 + DEFAULT_VIV_MARGIN)

    def locks(a):
        return [(x.source, x.direction) for x in a.shedding if x.classification == "lock_in"]

    lock = next(v for v, a in analyses.items()
                if locks(a) and all(src == "buoy" for src, _ in locks(a)))
    locked = analyses[lock]
    followed = {(x.source, x.direction): (x.mode_family, x.nearest_mode)
                for x in locked.shedding if x.classification == "lock_in"}
    families = {"in_plane": 0, "out_of_plane": 1}

    def near(a):
        for x in a.shedding:
            if (x.source, x.direction) not in followed:
                continue
            family, mode = followed[x.source, x.direction]
            index = families[family]
            ids = track_modes(np.arange(1, settings.mode_count + 1),
                              locked.mode_shapes[index], a.mode_shapes[index])
            hz = (a.in_plane_hz, a.out_of_plane_hz)[index][list(ids).index(mode)]
            if abs(hz - x.excitation_hz) <= wide * x.excitation_hz:
                return True
        return False

    hold = [v for v, a in analyses.items() if not locks(a) and near(a)]
    quiet = []
    for v, a in analyses.items():   # spaced well beyond the deadband, away from lock and hold
        if not locks(a) and not near(a) and all(abs(v - u) > 0.02 for u in
                                                quiet + [lock] + hold[:1]):
            quiet.append(v)
    return lock, hold, quiet, analyses


def test_viv_warning_and_hysteresis(ros, monitor_io, launch_node):
    system, settings = table1()
    lock, hold, quiet, analyses = _buoy_lock_in_speeds(system, settings)
    assert hold, "physics: expected currents just outside the lock-in band"
    assert len(quiet) > DEFAULT_VIV_CLEAR_AFTER
    node = launch_node(params={"viv.warn_strumming": False})   # the lock-in machine alone
    stamp = [0]

    def send(speed):
        stamp[0] += 1
        monitor_io.send_current(speed, 0.0, stamp[0] * S)
        return monitor_io.wait_analysis_status(stamp[0] * S)

    assert level_of(send(quiet[0])) == OK
    status = send(lock)
    assert level_of(status) == WARN and "VIV" in status.message and "buoy" in status.message
    assert "lock_in" in status.message
    # just outside the band: the raw classification is clear, the warning holds
    status = send(hold[0])
    assert level_of(status) == WARN and values_of(status)["VIV quiet analyses"] == \
        f"0/{DEFAULT_VIV_CLEAR_AFTER}"
    # quiet currents: still WARN for N - 1 analyses, cleared at the N-th
    for i, speed in enumerate(quiet[1:DEFAULT_VIV_CLEAR_AFTER + 1], start=1):
        status = send(speed)
        expected = WARN if i < DEFAULT_VIV_CLEAR_AFTER else OK
        assert level_of(status) == expected, (i, speed, status.message)
    # the warning was logged (throttled)
    ros.spin_until(lambda: "VIV" in node.output(), 5, "the VIV log line")
    assert "VIV warning cleared" in node.output() or ros.spin_until(
        lambda: "VIV warning cleared" in node.output(), 5, "the clear log line")


def test_warn_multi_mode_option(ros, monitor_io, launch_node):
    system, settings = table1()
    speeds = [round(v, 3) for v in np.arange(0.2, 3.0, 0.01)]
    multi = []
    for v in speeds:
        a = analyze(system, v, 0.0, settings)
        classes = {x.classification for x in a.shedding}
        if "multi_mode" in classes and "lock_in" not in classes:
            multi.append(v)
    assert len(multi) >= 2, "physics: the dense cable modes should give multi-mode excitation"
    launch_node(params={"viv.warn_strumming": False})
    monitor_io.send_current(multi[0], 0.0, 1 * S)
    assert level_of(monitor_io.wait_analysis_status(1 * S)) == OK
    [result] = ros.set_parameters({"viv.warn_multi_mode": True})
    assert result.successful
    monitor_io.send_current(multi[1], 0.0, 2 * S)
    status = monitor_io.wait_analysis_status(2 * S)
    assert level_of(status) == WARN and "multi_mode" in status.message
