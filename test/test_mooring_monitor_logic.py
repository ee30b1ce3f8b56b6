"""Unit tests of cable_buoy_ros.monitor.monitor (pure logic, no ROS) and cable_buoy_ros.ros.messages.

Expected numbers come from the physics core, called here with the same
inputs, or from the documented rules (deadband, hysteresis, staleness).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from monitor_steps import update_current, update_parameters, update_parameters_message

import rclpy_messages as messages
from cable_buoy_ros.monitor import cdr
from cable_buoy_ros import physics
from cable_buoy_ros.monitor.monitor import (
    DEFAULT_VIV_CLEAR_AFTER,
    DEFAULT_VIV_MARGIN,
    MAX_CURRENT_SPEED,
    Level,
    Monitor,
    VivHysteresis,
)
from cable_buoy_ros.monitor.params_file import MAX_YAML_BYTES, parameters_from_yaml
from cable_buoy_ros.physics import AnalysisSettings, ParameterError, SystemParameters, analyze
from conftest import volume_for_weight_ratio

S = 1_000_000_000




# ---------------------------------------------------------------- currents
def test_max_speed_is_the_physics_limit():
    assert MAX_CURRENT_SPEED == physics.MAX_CURRENT_SPEED


def test_analysis_equals_physics_for_the_same_input():
    monitor = Monitor()
    update = update_current(monitor, 0.3, -0.4, 5 * S)
    expected = analyze(SystemParameters(), 0.3, -0.4, AnalysisSettings())
    assert update.ok and update.stamp_ns == 5 * S
    np.testing.assert_array_equal(update.analysis.in_plane_hz, expected.in_plane_hz)
    np.testing.assert_array_equal(update.analysis.out_of_plane_hz, expected.out_of_plane_hz)
    assert monitor.analysis is update.analysis


def test_a_result_older_than_the_one_taken_is_dropped():
    # the node answers a covered current at once while the worker may still compute an
    # older one: that older result must not replace the newer analysis
    monitor = Monitor({"modes.model": "taut"})
    older = monitor.on_current(0.3, 0.0, 1 * S, 1 * S)
    newer = monitor.on_current(0.6, 0.0, 2 * S, 2 * S)
    assert newer.request.sequence == older.request.sequence + 1
    answer = analyze(monitor.system, 0.6, 0.0, monitor.settings)
    settled = monitor.settle(newer, 2 * S, answer)
    assert settled.update.analysis is answer and monitor.analysis is answer
    late = monitor.on_analysis(older.request, monitor.compute(older.request), 3 * S)
    assert late.publications == () and late.update is None
    assert monitor.analysis is answer and monitor.counts["analyses_dropped"] == 1
    # in order, both are taken
    first = monitor.on_current(0.9, 0.0, 4 * S, 4 * S)
    second = monitor.on_current(1.2, 0.0, 5 * S, 5 * S)
    for step in (first, second):
        assert monitor.on_analysis(step.request, monitor.compute(step.request), 6 * S).update.ok
    assert monitor.current == (1.2, 0.0) and monitor.counts["analyses_dropped"] == 1


@pytest.mark.parametrize("east, north, reason", [
    (math.nan, 0.0, "not finite"),
    (0.0, math.inf, "not finite"),
    (-math.inf, 0.0, "not finite"),
    (8.0, 8.0, "must be <= 10 m/s"),          # 11.3 m/s
    (10.0001, 0.0, "must be <= 10 m/s"),
])
def test_invalid_current_is_rejected_and_keeps_the_last_good_state(east, north, reason):
    monitor = Monitor()
    good = update_current(monitor, 0.5, 0.0, 1 * S)
    update = update_current(monitor, east, north, 2 * S)
    assert update.outcome == "rejected" and reason in update.error
    assert monitor.analysis is good.analysis
    assert monitor.current == (0.5, 0.0)
    status = monitor.status(2 * S)
    assert status.level == Level.ERROR and reason in status.message
    # the next valid current clears the error
    assert update_current(monitor, 0.6, 0.0, 3 * S).ok
    assert monitor.status(3 * S).level < Level.ERROR


def test_speed_exactly_at_the_limit_is_accepted():
    monitor = Monitor()
    update = update_current(monitor, 6.0, 8.0, 1 * S)  # |v| = 10 m/s
    assert update.outcome != "rejected"


def test_deadband_is_measured_from_the_last_analysed_current():
    monitor = Monitor(options={"current.deadband": 0.01})
    assert update_current(monitor, 0.5, 0.0, 1 * S).ok
    assert update_current(monitor, 0.506, 0.0, 2 * S) is None          # 0.006 <= 0.01
    assert update_current(monitor, 0.5, 0.008, 3 * S) is None          # 0.008 <= 0.01
    # drift: 0.512 is 0.006 from the last received but 0.012 from the last analysed
    update = update_current(monitor, 0.512, 0.0, 4 * S)
    assert update is not None and update.ok and update.current == (0.512, 0.0)
    assert monitor.counts["deadband_skipped"] == 2
    assert monitor.analysis_stamp_ns == 4 * S


def test_currents_to_analyse_are_those_the_monitor_then_analyses():
    """The replay computes ahead only what currents_to_analyse names: exactly the currents
    on_current then requests, invalid ones and deadband repeats left out."""
    monitor = Monitor(options={"current.deadband": 0.01}, parameters={"modes.model": "taut"})
    update_current(monitor, 0.5, 0.0, 1 * S)
    rng = np.random.default_rng(4)
    currents = [(float(0.5 + step), 0.0) for step in np.cumsum(rng.uniform(-0.008, 0.012, 60))]
    currents[5], currents[17] = (math.nan, 0.0), (11.0, 0.0)      # rejected, no new reference
    currents[30] = currents[29]                                   # a repeat
    expected = monitor.currents_to_analyse(currents)
    analysed = []
    for k, (east, north) in enumerate(currents):
        step = monitor.on_current(east, north, 0, (2 + k) * S)
        if step.request is not None:
            analysed.append(step.request.current)
        monitor.settle(step, (2 + k) * S)
    assert analysed == expected
    assert 10 < len(expected) < 55            # the deadband took some, not all


def test_deadband_skip_refreshes_staleness_but_not_outputs():
    monitor = Monitor(options={"current.deadband": 0.01, "stale_timeout": 1.0})
    update_current(monitor, 0.5, 0.0, 1 * S)
    assert update_current(monitor, 0.5, 0.0, 2 * S, received_ns=2 * S) is None
    assert monitor.status(int(2.9 * S)).level != Level.STALE   # 0.9 s after the skipped one
    assert monitor.status(int(3.1 * S)).level == Level.STALE
    assert monitor.analysis_stamp_ns == 1 * S


def test_zero_deadband_reanalyses_any_change_but_not_a_repeat():
    monitor = Monitor(options={"current.deadband": 0.0})
    update_current(monitor, 0.5, 0.0, 1 * S)
    assert update_current(monitor, 0.5, 0.0, 2 * S) is None
    assert update_current(monitor, 0.5 + 1e-9, 0.0, 3 * S).ok


# -------------------------------------------------------------- parameters
@pytest.mark.parametrize("mapping, reason", [
    ({"buoy.mass": 60.0, "cable.length": -1.0}, "cable.length"),
    ({"buoy.mass": 60.0, "cable.lenght": 40.0}, "unknown"),
    ({"buoy.mass": "heavy"}, "must be a number"),
    ({"buoy.mass": True}, "must be a number"),
    ({"buoy.mass": math.nan}, "not finite"),
    ({"modes.count": 2.5}, "integer"),
    ({"modes.model": "exact"}, "modes.model"),
    ({1: 2.0}, "not a string"),
    # each in range before: no mooring, and numerically out of reach (overflow, singular
    # mass matrix, unbounded shedding frequency)
    ({"buoy.mass": 60.0, "cable.length": 0.05}, "cable.length"),
    ({"buoy.mass": 60.0, "cable.density": 1e-300}, "cable.density"),
    ({"buoy.mass": 60.0, "buoy.diameter": 1e-300}, "buoy.diameter"),
    ({"buoy.mass": 60.0, "gravity": 1e-300}, "gravity"),
    # every value in range, a 5000 t buoy on 50 m of 6 mm line: z_1 = 3.4e6
    ({"buoy.mass": 5e6, "buoy.volume": 0.0, "buoy.diameter": 26.7, "cable.diameter": 0.006,
      "cable.density": 1100.0, "cable.length": 50.0}, "mass ratio z_1"),
])
def test_parameter_update_is_rejected_whole(mapping, reason):
    monitor = Monitor()
    good = update_current(monitor, 0.5, 0.0, 1 * S)
    before = monitor.parameter_mapping()
    result = update_parameters(monitor, mapping)
    assert not result.accepted and reason in result.error and result.update is None
    assert monitor.parameter_mapping() == before          # buoy.mass not applied either
    assert monitor.analysis is good.analysis
    status = monitor.status(1 * S)
    assert status.level == Level.ERROR and "parameter set rejected" in status.message


def test_statically_infeasible_update_is_rejected():
    monitor = Monitor()
    volume = volume_for_weight_ratio(0.9)
    assert SystemParameters(buoy=physics.BuoyParameters(volume=volume)).weight_ratio == \
        pytest.approx(0.9)
    result = update_parameters(monitor, {"buoy.volume": volume})
    assert not result.accepted and "R_w" in result.error
    assert monitor.system == SystemParameters()


def test_accepted_update_reanalyses_with_the_new_parameters_and_reports_changes():
    monitor = Monitor()
    update_current(monitor, 0.4, 0.3, 7 * S)
    result = update_parameters(monitor, {"buoy.mass": 60, "cable.length": 42, "modes.count": 4,
                                        "gravity": 9.81})   # ints for floats; gravity unchanged
    assert result.accepted
    assert result.changed == {"buoy.mass": 60.0, "cable.length": 42.0, "modes.count": 4}
    assert isinstance(monitor.system.buoy.mass, float)
    system = physics.system_from_mapping({"buoy.mass": 60.0, "cable.length": 42.0})
    settings = physics.settings_from_mapping({"modes.count": 4})
    expected = analyze(system, 0.4, 0.3, settings)
    assert result.update.ok and result.update.cause == "parameters"
    assert result.update.stamp_ns == 7 * S       # the stamp of the current analysed
    np.testing.assert_array_equal(result.update.analysis.in_plane_hz, expected.in_plane_hz)
    assert len(result.update.analysis.in_plane_hz) == 4
    # an update that changes nothing does not re-analyse
    again = update_parameters(monitor, {"buoy.mass": 60.0})
    assert again.accepted and again.changed == {} and again.update is None


def test_parse_failure_is_recorded_until_the_next_accepted_update():
    monitor = Monitor()
    update_current(monitor, 0.5, 0.0, 1 * S)
    assert not update_parameters_message(monitor, "{unclosed").accepted
    assert monitor.status(1 * S).level == Level.ERROR
    assert update_parameters(monitor, {"buoy.mass": 50.0}).accepted
    assert monitor.status(1 * S).level != Level.ERROR


def test_current_dependent_infeasibility_keeps_the_last_good_analysis():
    # a weak buoy (R_w = 1.3): a strong current lays the cable on the seabed
    volume = volume_for_weight_ratio(1.3)
    system = physics.system_from_mapping({"buoy.volume": volume})
    speeds = np.arange(0.05, 10.0, 0.05)
    infeasible = None
    for speed in speeds:
        try:
            analyze(system, float(speed), 0.0, AnalysisSettings())
        except physics.InfeasibleSystemError:
            infeasible = float(speed)
            break
    assert infeasible is not None, "physics: R_w = 1.3 should be infeasible in some current"
    monitor = Monitor({"buoy.volume": volume})
    good = update_current(monitor, 0.05, 0.0, 1 * S)
    assert good.ok
    bad = update_current(monitor, infeasible, 0.0, 2 * S)
    assert bad.outcome == "failed" and "seabed" in bad.error
    assert monitor.analysis is good.analysis and monitor.current == (infeasible, 0.0)
    status = monitor.status(2 * S)
    assert status.level == Level.ERROR and "seabed" in status.message
    # a bigger buoy makes the same current feasible: the parameter update re-analyses it
    result = update_parameters(monitor, {"buoy.volume": volume_for_weight_ratio(5.0)})
    assert result.accepted and result.update.ok
    assert monitor.status(2 * S).level < Level.ERROR


def test_options_are_validated():
    monitor = Monitor()
    with pytest.raises(physics.ParameterError):
        monitor.configure({"stale_timeout": 0.0})
    with pytest.raises(physics.ParameterError):
        monitor.configure({"current.deadband": -0.1})
    with pytest.raises(physics.ParameterError):
        monitor.configure({"viv.warn_multi_mode": 1})
    with pytest.raises(physics.ParameterError):
        monitor.configure({"deadband": 0.1})
    assert monitor.configure({"stale_timeout": 2, "current.deadband": 0.005}) == \
        {"stale_timeout": 2.0}


def test_invalid_initial_configuration_raises():
    with pytest.raises(physics.ParameterError):
        Monitor({"cable.length": 0.0})
    with pytest.raises(physics.InfeasibleSystemError):
        Monitor({"buoy.volume": volume_for_weight_ratio(0.5)})


# ---------------------------------------------------------------- staleness
def test_staleness_uses_reception_time():
    monitor = Monitor(options={"stale_timeout": 2.0})
    status = monitor.status(0)
    assert status.level == Level.STALE and "no current received yet" in status.message
    update_current(monitor, 0.2, 0.0, stamp_ns=100 * S, received_ns=10 * S)
    assert monitor.status(11 * S).level != Level.STALE
    assert monitor.status(12 * S).level != Level.STALE       # exactly the timeout: not yet
    status = monitor.status(int(12.5 * S))
    assert status.level == Level.STALE and "no current for 2.5 s" in status.message


def test_levels_merge_like_diagnostic_updater():
    monitor = Monitor(options={"stale_timeout": 1.0})
    update_current(monitor, 0.5, 0.0, 1 * S)
    update_current(monitor, math.nan, 0.0, 2 * S)
    status = monitor.status(5 * S)
    # STALE (3) outranks ERROR (2); both reasons are in the message, most severe first
    assert status.level == Level.STALE
    assert status.message.index("no current for") < status.message.index("current rejected")
    assert monitor.status(1 * S).message.startswith("current rejected")


def test_level_is_that_of_the_most_severe_condition_in_the_message():
    """Monitor.level (the CSV's status level) is the level of the status it describes."""
    monitor = Monitor(options={"stale_timeout": 1.0, "viv.warn_strumming": False})
    seen = []

    def check(now_ns, first_words):
        status = monitor.status(now_ns)
        assert monitor.level(now_ns) == status.level
        assert status.message.startswith(first_words), status.message
        seen.append(status.level)

    check(0, "no current received yet")
    update_current(monitor, 0.5, 0.0, 1 * S)
    check(1 * S, "OK")
    update_current(monitor, math.nan, 0.0, 2 * S)
    check(2 * S, "current rejected")
    check(5 * S, "no current for")
    update_current(monitor, 0.5, 0.0, 6 * S)
    update_parameters(monitor, {"buoy.mass": -1.0})
    check(6 * S, "parameter set rejected")
    assert seen == [Level.STALE, Level.OK, Level.ERROR, Level.STALE, Level.ERROR]


def test_status_values_are_ordered_and_complete():
    monitor = Monitor()
    update = update_current(monitor, 0.5, 0.5, 3 * S)
    status = monitor.status(3 * S)
    keys = [k for k, _ in status.values]
    assert keys == [k for k, _ in monitor.status(4 * S).values]   # same order every time
    assert len(keys) == len(set(keys))
    a = update.analysis
    assert status.value("in-plane [Hz]") == ", ".join(f"{v:.6g}" for v in a.in_plane_hz)
    assert float(status.value("tension at buoy [N]")) == \
        pytest.approx(float(a.equilibrium.tension_at_buoy), rel=1e-5)
    assert status.value("current stamp [s]") == "3.000000000"


# ---------------------------------------------------------------- hysteresis
def _shed(classification="clear", excitation=1.0, nearest=None, source="buoy",
          direction="cross_flow"):
    nearest = excitation if nearest is None else nearest
    return SimpleNamespace(source=source, direction=direction, classification=classification,
                           excitation_hz=excitation, nearest_hz=nearest,
                           frequency_ratio=excitation / nearest, mode_family="out_of_plane",
                           nearest_mode=1, shedding_hz=excitation)


BAND = 0.2


def _in_band(fraction):
    """A 'clear' assessment whose nearest mode is ``fraction`` * band * f_e away."""
    return _shed("clear", 1.0, 1.0 + fraction * BAND)


def test_viv_raises_at_once_and_clears_after_n_quiet_analyses():
    viv = VivHysteresis(margin=0.25, clear_after=3)
    assert viv.step([_shed("clear", 1.0, 2.0)], BAND).active is False
    step = viv.step([_shed("lock_in", 1.0, 1.05)], BAND)
    assert step.active and step.event == "raised"
    quiet = [_shed("clear", 1.0, 2.0)]
    assert viv.step(quiet, BAND).active and viv.quiet_count == 1
    assert viv.step(quiet, BAND).active and viv.quiet_count == 2
    step = viv.step(quiet, BAND)
    assert not step.active and step.event == "cleared"


def test_viv_holds_inside_the_widened_band_only():
    margin = 0.25
    viv = VivHysteresis(margin=margin, clear_after=2)
    viv.step([_shed("lock_in", 1.0, 1.0)], BAND)
    # 1.2 x band away: outside the lock-in band, inside band * (1 + margin): holds
    for _ in range(10):
        step = viv.step([_in_band(1.2)], BAND)
        assert step.active and step.quiet_count == 0 and step.triggers
    # 1.3 x band away: outside the widened band: counts as quiet
    assert viv.step([_in_band(1.3)], BAND).quiet_count == 1
    assert not viv.step([_in_band(1.3)], BAND).active


def test_viv_hold_is_keyed_on_the_source_that_raised():
    viv = VivHysteresis(margin=0.25, clear_after=1)
    viv.step([_shed("lock_in", source="buoy")], BAND)
    # the cable near its band does not hold a warning the buoy raised
    step = viv.step([_shed("clear", 1.0, 1.0 + 1.2 * BAND, source="cable")], BAND)
    assert not step.active and step.event == "cleared"


def test_viv_hold_follows_the_physical_mode_not_its_number():
    """Through a veering the mode that locked in changes its number by frequency: the hold
    follows its identity (as the Monitor tracks it with track_modes), not the nearest mode."""
    viv = VivHysteresis(margin=0.25, clear_after=1)
    # out-of-plane modes 1 and 2 (by frequency) are identities 3 and 4; mode 1 locks in
    before = {"out_of_plane": (np.array([3, 4]), np.array([1.05, 3.0]))}
    assert viv.step([_shed("lock_in", 1.0, 1.05)], BAND, identities=before).event == "raised"
    assert viv.keys == {("buoy", "cross_flow"): 3}
    # the nearest mode (number 1) is near the excitation, but it is identity 4 now: the
    # followed mode went to 3 Hz -- no hold
    swapped = {"out_of_plane": (np.array([4, 3]), np.array([1.0 + 1.2 * BAND, 3.0]))}
    step = viv.step([_in_band(1.2)], BAND, identities=swapped)
    assert not step.active and step.event == "cleared"
    # the other way round: the followed identity is number 2 and still in the widened band
    viv.step([_shed("lock_in", 1.0, 1.05)], BAND, identities=before)
    moved = {"out_of_plane": (np.array([4, 3]), np.array([5.0, 1.0 + 1.2 * BAND]))}
    step = viv.step([_shed("clear", 1.0, 5.0)], BAND, identities=moved)
    assert step.active and step.quiet_count == 0 and step.triggers
    # without shapes (other models) the nearest mode holds, as before
    viv = VivHysteresis(margin=0.25, clear_after=1)
    viv.step([_shed("lock_in", 1.0, 1.05)], BAND)
    assert viv.keys == {("buoy", "cross_flow"): None}
    assert viv.step([_in_band(1.2)], BAND).active


def test_monitor_tracks_mode_identity_through_a_veering():
    """In-plane modes 11 and 12 veer near 0.8 m/s (see test_physics_full): one update
    across it exchanges their identities, small steps keep them."""
    parameters = {"modes.count": 12, "modes.model": "full"}
    jump = Monitor(parameters, {"current.deadband": 0.0})
    update_current(jump, 0.7, 0.0, 1 * S)
    np.testing.assert_array_equal(jump.mode_identities["in_plane"], np.arange(1, 13))
    update_current(jump, 0.95, 0.0, 2 * S)
    np.testing.assert_array_equal(jump.mode_identities["in_plane"],
                                  list(range(1, 11)) + [12, 11])
    np.testing.assert_array_equal(jump.mode_identities["out_of_plane"], np.arange(1, 13))
    steps = Monitor(parameters, {"current.deadband": 0.0})
    for index, speed in enumerate(np.linspace(0.7, 0.95, 26)):
        update_current(steps, float(speed), 0.0, (index + 1) * S)
    np.testing.assert_array_equal(steps.mode_identities["in_plane"], np.arange(1, 13))
    # models without shapes track nothing
    taut = Monitor({"modes.model": "taut"})
    update_current(taut, 0.7, 0.0, 1 * S)
    assert taut.mode_identities == {}


def test_noisy_current_does_not_flicker():
    """A ratio dithering across the band edge flips the raw classification but not the warning."""
    rng = np.random.default_rng(3)
    viv = VivHysteresis(margin=DEFAULT_VIV_MARGIN, clear_after=DEFAULT_VIV_CLEAR_AFTER)
    raw_flips, warn_flips, last_raw, last_warn = 0, 0, None, None
    for _ in range(500):
        fraction = 1.0 + rng.normal(0.0, 0.08)   # distance to the mode: band edge +- noise
        raw = "lock_in" if fraction <= 1.0 else "clear"
        active = viv.step([_shed(raw, 1.0, 1.0 + fraction * BAND)], BAND).active
        raw_flips += last_raw is not None and raw != last_raw
        warn_flips += last_warn is not None and active != last_warn
        last_raw, last_warn = raw, active
    assert raw_flips > 100          # the classification flickers...
    assert warn_flips <= 1          # ...the warning is raised once and then does not
    assert last_warn


def test_a_pair_gone_multi_mode_does_not_hold_the_warning():
    """The cable raises on an isolated mode, then sheds into its dense high modes: those
    always have a mode near the excitation, but multi-mode must not keep the warning."""
    viv = VivHysteresis(margin=0.25, clear_after=2)
    viv.step([_shed("lock_in", source="cable")], BAND)
    dense = [_shed("multi_mode", 1.0, 1.01, source="cable")]
    assert viv.step(dense, BAND).quiet_count == 1
    step = viv.step(dense, BAND)
    assert not step.active and step.event == "cleared"
    viv.step([_shed("lock_in", source="cable")], BAND)
    assert viv.step(dense, BAND, warn_multi_mode=True).active   # unless multi-mode warns


def test_multi_mode_raises_only_when_enabled():
    assert not VivHysteresis().step([_shed("multi_mode")], BAND).active
    assert VivHysteresis().step([_shed("multi_mode")], BAND, warn_multi_mode=True).active


def test_viv_hysteresis_constructor_checks():
    with pytest.raises(ValueError):
        VivHysteresis(margin=-0.1)
    with pytest.raises(ValueError):
        VivHysteresis(clear_after=0)


def _buoy_assessment(analysis, direction="cross_flow"):
    return next(a for a in analysis.shedding if a.source == "buoy" and a.direction == direction)


def test_viv_warning_with_physics():
    """Buoy shedding meeting a mode raises WARN; quiet currents clear it after N analyses."""
    system, settings = SystemParameters(), AnalysisSettings()
    speeds = np.round(np.arange(0.05, 3.0, 0.01), 4)
    analyses = {float(v): analyze(system, float(v), 0.0, settings) for v in speeds}
    lock = next(v for v, a in analyses.items() if any(
        x.source == "buoy" and x.classification == "lock_in" for x in a.shedding)
        and not any(x.classification == "lock_in" and x.source == "cable" for x in a.shedding))
    wide = settings.band * (1.0 + DEFAULT_VIV_MARGIN)
    raised_keys = {(x.source, x.direction) for x in analyses[lock].shedding
                   if x.classification == "lock_in"}

    def quiet(a):
        return not any(x.classification == "lock_in" for x in a.shedding) and not any(
            (x.source, x.direction) in raised_keys
            and abs(x.nearest_hz - x.excitation_hz) <= wide * x.excitation_hz
            for x in a.shedding)

    quiet_speeds = [v for v, a in analyses.items() if quiet(a)]
    assert len(quiet_speeds) >= DEFAULT_VIV_CLEAR_AFTER
    monitor = Monitor(options={"viv.warn_strumming": False})  # the lock-in machine alone
    stamp = 1
    update = update_current(monitor, quiet_speeds[0], 0.0, stamp * S)
    assert not update.viv.active and monitor.status(stamp * S).level == Level.OK
    stamp += 1
    update = update_current(monitor, lock, 0.0, stamp * S)
    assert update.viv.event == "raised"
    status = monitor.status(stamp * S)
    assert status.level == Level.WARN and "buoy" in status.message and "lock_in" in status.message
    trigger = update.viv.triggers[0]        # the issue: source, direction, mode, f_s, f_n, V_r
    for text in (trigger.direction.replace("_", "-"), f"mode {trigger.nearest_mode}",
                 f"f_s {trigger.shedding_hz:.4g} Hz", f"f_n {trigger.nearest_hz:.4g} Hz",
                 f"reduced velocity {trigger.reduced_velocity:.3g}"):
        assert text in status.message
    for i, speed in enumerate(quiet_speeds[1:DEFAULT_VIV_CLEAR_AFTER + 1], start=1):
        stamp += 1
        update = update_current(monitor, speed, 0.0, stamp * S)
        expected_active = i < DEFAULT_VIV_CLEAR_AFTER
        assert update.viv.active is expected_active, (i, speed)
        assert (monitor.status(stamp * S).level == Level.WARN) is expected_active


# ---------------------------------------------------------------- messages
@pytest.mark.parametrize("text, reason", [
    ("cable.length: [1, 2]", "not a scalar"),
    ("cable: {length: 40}", "not a scalar"),
    ("buoy.mass: ~", "not a scalar"),
    ("- 1\n- 2", "must be a mapping"),
    ("", "empty"),
    ("{}", "empty"),
    ("buoy.mass: [1", "malformed YAML"),
    ("a: 1\na: *x", "malformed YAML"),
    ("1: 2.0", "not a string"),
    ("x: " + "9" * MAX_YAML_BYTES, "exceeds the limit"),
    ("!!python/object:os.system {}", "malformed YAML"),
    # each once escaped as an exception other than ParameterError and killed the node
    ("buoy.mass: !!float abc", "a value cannot be read"),
    ("modes.count: !!int x", "a value cannot be read"),
    ('buoy.mass: !!float ""', "cannot be read .IndexError"),
    ("fast_path: !!bool maybe", "cannot be read .KeyError"),
    ('buoy.mass: !!timestamp ""', "cannot be read .AttributeError"),
    ("buoy.mass: " + "9" * 5000, "a value cannot be read"),     # past Python's int digits
    ("buoy.mass: " + "[" * 1000 + "]" * 1000, "nested too deeply"),
    # refused as rcl refuses them: nine levels of nine (317 bytes) once took 36 GiB to
    # describe; five here, so that a loader taking aliases again fails on the reason
    ("a: &x 1.0\nbuoy.mass: *x", "aliases"),
    ("l0: &l0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]\n" for k in range(1, 5))
     + "buoy.mass: *l4", "aliases"),
])
def test_parameters_yaml_is_checked(text, reason):
    with pytest.raises(ParameterError, match=reason):
        parameters_from_yaml(text)
    assert not update_parameters_message(Monitor(), text).accepted


@pytest.mark.parametrize("text, reason", [
    ("stale_timeout: 5.0", "stale_timeout is a node option: set as ROS parameters"),
    ("buoy.mass: 60.0\nmooring_id: m2\ncurrent.deadband: 0.01",
     "mooring_id, current.deadband are node options"),
    ("buoy.mass: " + "9" * 400, "buoy.mass = an integer of about 400 digits is out of range"),
    ("modes.count: " + "9" * 400, "modes.count = an integer of about 400 digits is out of range"),
])
def test_parameters_message_rejection_names_what_is_wrong(text, reason):
    """Node options are no model inputs (once "unknown ... (did you mean stale_timeout?)");
    an integer beyond every float is out of range (once an OverflowError)."""
    monitor = Monitor()
    good = update_current(monitor, 0.5, 0.0, 1 * S)
    result = update_parameters_message(monitor, text, 2 * S)
    assert not result.accepted and reason in result.error, result.error
    assert monitor.analysis is good.analysis and monitor.system == SystemParameters()
    assert monitor.status(2 * S).level == Level.ERROR


def test_a_current_stamped_past_builtin_time_is_rejected():
    """sec 2147483647 with nanosec 1e9 are legal fields (nanosec is a uint32) but one
    nanosecond past the last stamp builtin_interfaces/Time holds: the outputs could not
    carry it (an encoding error once killed the node), so the current is rejected."""
    monitor = Monitor()
    good = update_current(monitor, 0.5, 0.0, 1 * S, received_ns=1 * S)
    for stamp_ns in (2**31 * S, -2**31 * S - 1):
        update = update_current(monitor, 0.6, 0.0, stamp_ns, received_ns=2 * S)
        assert update.outcome == "rejected" and "builtin_interfaces/Time" in update.error
        assert monitor.analysis is good.analysis and monitor.current == (0.5, 0.0)
    last = 2**31 * S - 1
    step = monitor.settle(monitor.on_current(0.6, 0.0, last, 3 * S), 3 * S)
    assert step.update.ok
    [outputs, _] = cdr.encode(step.publications)           # the analysis, the diagnostics
    equilibrium = deserialize_message(dict(outputs)["equilibrium"], Float64MultiArray)
    assert cdr.equilibrium_stamp_ns(cdr.equilibrium_from_message(equilibrium)) == last


def test_a_clock_change_restarts_the_age_of_the_last_current():
    """use_sim_time switched at run time, or a /clock going back: the age on the new clock
    counts from the change (it was negative: never STALE)."""
    monitor = Monitor(options={"stale_timeout": 10.0})
    update_current(monitor, 0.5, 0.0, 1 * S, received_ns=1_000 * S)
    monitor.on_clock_change(5 * S)
    assert monitor.level(14 * S) != Level.STALE
    assert monitor.level(16 * S) == Level.STALE
    assert "no current for 11.0 s" in monitor.status(16 * S).message


def test_parameters_yaml_reads_floats_like_rcl():
    mapping = parameters_from_yaml(
        "cable.axial_stiffness: 3.1e6\nbuoy.mass: 60\nbuoy.volume: .nan\nmodes.model: taut")
    assert mapping["cable.axial_stiffness"] == 3.1e6
    assert mapping["buoy.mass"] == 60 and isinstance(mapping["buoy.mass"], int)
    assert math.isnan(mapping["buoy.volume"])
    assert mapping["modes.model"] == "taut"


def test_equilibrium_layout_and_values():
    analysis = analyze(SystemParameters(), 0.6, 0.8, AnalysisSettings())
    msg = messages.equilibrium_message(analysis, 12 * S + 5)
    assert msg.layout.dim[0].label == ",".join(messages.EQUILIBRIUM_FIELDS)
    assert msg.layout.dim[0].size == msg.layout.dim[0].stride == len(msg.data) == \
        len(messages.EQUILIBRIUM_FIELDS)
    values = cdr.equilibrium_from_message(msg)
    eq = analysis.equilibrium
    assert (values["stamp_sec"], values["stamp_nanosec"]) == (12.0, 5.0)
    assert cdr.equilibrium_stamp_ns(values) == 12 * S + 5
    assert values["speed"] == pytest.approx(1.0)
    assert values["heading"] == pytest.approx(math.atan2(0.8, 0.6))
    assert values["tension_buoy"] == float(eq.tension_at_buoy)
    assert values["tension_anchor"] == float(eq.tension_at_anchor)
    np.testing.assert_array_equal([values["buoy_east"], values["buoy_north"], values["buoy_up"]],
                                  analysis.buoy_position_enu)
    np.testing.assert_array_equal(
        [values["anchor_load_east"], values["anchor_load_north"], values["anchor_load_up"]],
        analysis.anchor_load_enu)
    assert values["closed_form_valid"] in (0.0, 1.0)
    # physics sanity: the buoy is displaced downstream, along the current
    assert math.atan2(values["buoy_north"], values["buoy_east"]) == \
        pytest.approx(values["heading"])


def test_tangent_quaternion_rotates_x_onto_the_direction():
    for direction in ([1, 0, 0], [0, 1, 0], [0.3, -0.4, 0.866], [-1, -1, -1], [0, 0, 1]):
        q = messages.tangent_quaternion(direction)
        w, x, y, z = q.w, q.x, q.y, q.z
        rotated_x = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
        unit = np.asarray(direction, float) / np.linalg.norm(direction)
        np.testing.assert_allclose(rotated_x, unit, atol=1e-12)
        assert w * w + x * x + y * y + z * z == pytest.approx(1.0)


def test_path_and_markers_follow_the_shape():
    analysis = analyze(SystemParameters(), 0.0, -1.0, AnalysisSettings())
    path = messages.path_message(analysis, "anchor", 3 * S)
    shape = analysis.shape_enu
    assert path.header.frame_id == "anchor" and path.header.stamp.sec == 3
    assert len(path.poses) == len(shape)
    np.testing.assert_array_equal(
        [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses], shape)
    markers = messages.marker_array(analysis, "anchor", 3 * S, buoy_diameter=0.6).markers
    cable = next(m for m in markers if m.ns == "cable")
    buoy = next(m for m in markers if m.ns == "buoy")
    assert cable.type == cable.LINE_STRIP and buoy.type == buoy.SPHERE
    tension = np.asarray(analysis.equilibrium.tension)
    reds = np.array([c.r for c in cable.colors])
    assert int(np.argmax(reds)) == int(np.argmax(tension))   # reddest = highest tension
    assert int(np.argmin(reds)) == int(np.argmin(tension))
    assert buoy.scale.x == 0.6
    np.testing.assert_array_equal([buoy.pose.position.x, buoy.pose.position.y,
                                   buoy.pose.position.z], analysis.buoy_position_enu)


def test_strumming_is_its_own_warning_and_does_not_mask_a_buoy_lock_in():
    """A cable shedding over many modes at once (strumming: at 1 m/s on Table 1, 12.5 Hz over
    out-of-plane modes around 32 at reduced velocity 5) is a WARN condition of its own by
    default, named without numbers (those are in the values, and a changed message is
    published at once); a buoy lock-in at the same time shows beside it."""
    system, settings = SystemParameters(), AnalysisSettings()
    speeds = np.round(np.arange(0.3, 3.0, 0.01), 4)
    analyses = {float(v): analyze(system, float(v), 0.0, settings) for v in speeds}

    def strums(a):
        return any(x.source == "cable" and x.classification == "multi_mode" for x in a.shedding)

    both = next(v for v, a in analyses.items() if strums(a) and any(
        x.source == "buoy" and x.classification == "lock_in" for x in a.shedding))
    only = next(v for v, a in analyses.items() if strums(a) and not any(
        x.classification == "lock_in" for x in a.shedding))
    monitor = Monitor()
    update_current(monitor, only, 0.0, 1 * S)
    status = monitor.status(1 * S)
    assert status.level == Level.WARN and not monitor.viv_active
    assert status.message.startswith("strumming: cable cross-flow shedding over out-of-plane "
                                     "modes")
    assert "modes" in status.value("VIV cable cross_flow") and "in band" in \
        status.value("VIV cable cross_flow")
    update_current(monitor, both, 0.0, 2 * S)
    status = monitor.status(2 * S)
    assert monitor.viv_active and "VIV: buoy" in status.message and "strumming" in status.message
    quiet = Monitor(options={"viv.warn_strumming": False})
    update_current(quiet, only, 0.0, 1 * S)
    assert quiet.status(1 * S).level == Level.OK


def test_a_numerical_failure_is_an_error_naming_it_and_keeps_the_last_good_analysis():
    """Any failure of the computation, not only InfeasibleSystemError, is reported and
    survived: here the physics raises what a division by zero would."""
    calls = []

    def fragile(system, east, north, settings):
        calls.append(east)
        if east > 1.0:
            raise ZeroDivisionError("float division by zero")
        return analyze(system, east, north, settings)

    monitor = Monitor({"modes.model": "taut"}, analyze=fragile)
    good = update_current(monitor, 0.5, 0.0, 1 * S)
    bad = update_current(monitor, 1.5, 0.0, 2 * S)
    assert bad.outcome == "failed" and "ZeroDivisionError: float division by zero" in bad.error
    assert monitor.analysis is good.analysis
    status = monitor.status(2 * S)
    assert status.level == Level.ERROR and "numerical failure" in status.message
    assert update_current(monitor, 0.6, 0.0, 3 * S).ok
    assert monitor.level(3 * S) != Level.ERROR and calls == [0.5, 1.5, 0.6]
