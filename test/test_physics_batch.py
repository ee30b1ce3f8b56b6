"""analyze_batch against analyze, and the windowed taut screen against every-mode screens.

Three references:

* ``analyze(system, e, n, settings)`` for each current of ``analyze_batch``;
* the screen as it was: every mode from 1 up to (1 + band) x the highest
  excitation (``count=`` lists, the count ``analyze`` used), screened by
  index (``_full_list_screen``, the screen of commit f096726);
* the root solvers of commit f096726 (``_Head``), for the published
  frequencies.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cable_buoy_ros.physics import (AnalysisSettings, BuoyParameters, ClosedFormComparison,
                                    Equilibrium, InfeasibleSystemError, ModalParameters,
                                    ParameterError, SheddingAssessment, SystemParameters,
                                    analyze, analyze_batch, in_plane_eigenvalues, modal_parameters,
                                    out_of_plane_eigenvalues, required_frequency,
                                    shedding_excitations, solve_equilibrium,
                                    variable_tension_eigenvalues)
from cable_buoy_ros.physics import analysis, variable_tension
from cable_buoy_ros.physics.viv import CLASSIFICATIONS, DIRECTIONS, frozen_instance
from conftest import worst_differences

TABLE1 = SystemParameters()
SYSTEMS = {                     # z1 from 0.1 to 100; R_w from 2 to 9
    "table1": TABLE1,
    "light": SystemParameters(buoy=BuoyParameters(mass=4.0, volume=0.05,
                                                  added_mass_coefficient=0.0)),
    "medium": SystemParameters(buoy=BuoyParameters(mass=400.0, volume=0.6)),
    "heavy": SystemParameters(buoy=BuoyParameters(mass=2539.0, volume=2.6)),
}
SPEEDS = (0.0, 1e-9, 1e-6, 1e-3, 0.01, 0.05, 0.13, 0.3, 0.55, 0.8, 1.0, 1.2, 1.55, 1.9, 2.3,
          2.7, 3.1, 3.6, 4.0)
BANDS = (0.05, 0.12, 0.2, 0.33, 0.5)
_record, _report = worst_differences("largest differences:", 55)


# ----------------------------------------------------------- references
def _full_list_screen(sources, in_plane_hz, out_of_plane_hz, band):
    """The screen of commit f096726: mode numbers are positions in full lists."""
    results = []
    for source, diameter, flow_speed, shedding_hz in sources:
        for direction, family, frequencies, multiple in (
                ("cross_flow", "out_of_plane", np.asarray(out_of_plane_hz), 1.0),
                ("in_line", "in_plane", np.asarray(in_plane_hz), 2.0)):
            excitation = multiple * shedding_hz
            distance = np.abs(frequencies - excitation)
            in_band = np.flatnonzero(distance <= band * excitation) if excitation > 0.0 \
                else np.empty(0, int)
            nearest = int(np.argmin(distance))
            nearest_hz = float(frequencies[nearest])
            results.append(SheddingAssessment(
                source=source, direction=direction, mode_family=family,
                shedding_hz=shedding_hz, excitation_hz=excitation, flow_speed=flow_speed,
                band_modes=tuple(int(i) + 1 for i in in_band), nearest_mode=nearest + 1,
                nearest_hz=nearest_hz, frequency_ratio=excitation / nearest_hz,
                reduced_velocity=flow_speed / (nearest_hz * diameter),
                classification=CLASSIFICATIONS[min(len(in_band), 2)]))
    return tuple(results)


def _full_lists(system, speed, settings, out_of_plane_roots=out_of_plane_eigenvalues,
                in_plane_roots=in_plane_eigenvalues):
    """Every mode up to the screen's frequency, as analyze computed them before windows."""
    equilibrium = solve_equilibrium(system, speed)
    modal = modal_parameters(system, equilibrium)
    sources = shedding_excitations(system, equilibrium, settings)
    limit_eta = required_frequency(sources, settings.band) / modal.frequency_scale
    if settings.model == "taut":
        count = max(settings.mode_count, int(limit_eta / math.pi) + 3)
        out_of_plane = out_of_plane_roots(modal.mass_ratio, count=count)
        in_plane = in_plane_roots(modal.lambda_squared, modal.mass_ratio, modal.strain,
                                  count=count, out_of_plane=out_of_plane)
    else:
        packing = math.sqrt(equilibrium.tension_at_buoy / equilibrium.tension_at_anchor)
        # the level of SOLVED_MODE_LEVELS at or above the screen's count (the basis follows it)
        count = analysis.solved_mode_count(settings, int(limit_eta * packing / math.pi) + 3)
        in_plane, out_of_plane = variable_tension_eigenvalues(system, equilibrium, count)
    return sources, in_plane * modal.frequency_scale, out_of_plane * modal.frequency_scale


class _Head:
    """The taut root solvers of commit f096726 (bracketed Newton, eqs 30 and 32)."""

    @staticmethod
    def bracketed_newton(function, lower, upper, lower_sign, xtol=1e-13, maxiter=100,
                         guess=None):
        arrays = [np.asarray(lower, float), np.asarray(upper, float),
                  np.asarray(lower_sign, float)]
        if guess is not None:
            arrays.append(np.asarray(guess, float))
        arrays = [array.copy() for array in np.broadcast_arrays(*arrays)]
        lower, upper, lower_sign = arrays[:3]
        if guess is None:
            x = 0.5 * (lower + upper)
        else:
            margin = 1e-9 * (upper - lower)
            x = np.clip(arrays[3], lower + margin, upper - margin)
        with np.errstate(divide="ignore", invalid="ignore"):
            for _ in range(maxiter):
                value, derivative = function(x)
                if value.shape != x.shape:
                    x, lower, upper, lower_sign = (np.broadcast_to(a, value.shape).copy()
                                                   for a in (x, lower, upper, lower_sign))
                on_lower_side = np.sign(value) == lower_sign
                lower = np.where(on_lower_side, x, lower)
                upper = np.where(on_lower_side, upper, x)
                newton = x - value / derivative
                newton[value == 0.0] = x[value == 0.0]
                inside = (newton >= lower) & (newton <= upper)
                new_x = np.where(inside, newton, 0.5 * (lower + upper))
                converged = np.abs(new_x - x) <= xtol * np.maximum(np.abs(new_x), 1.0)
                x = new_x
                if converged.all():
                    break
        return x

    @classmethod
    def out_of_plane(cls, mass_ratio, count):
        index = np.arange(1, count + 1, dtype=float)
        z1 = np.asarray(mass_ratio, float)[..., None]
        lower, upper = (index - 1.0) * math.pi, (index - 0.5) * math.pi
        sign = np.where(index % 2 == 1, 1.0, -1.0)

        def function(eta):
            sin, cos = np.sin(eta), np.cos(eta)
            return cos - z1 * eta * sin, -(1.0 + z1) * sin - z1 * eta * cos

        with np.errstate(divide="ignore"):
            guess = np.where(index > 1, lower + np.arctan(1.0 / (z1 * lower)),
                             1.0 / np.sqrt(z1 + 4.0 / math.pi**2))
        return cls.bracketed_newton(function, lower, upper, sign, guess=guess)

    @classmethod
    def in_plane(cls, lambda_squared, mass_ratio, strain, count, out_of_plane):
        brackets = out_of_plane[..., :count]
        lower = np.concatenate([np.zeros(brackets.shape[:-1] + (1,)), brackets[..., :-1]], -1)
        sign = np.where(np.arange(1, count + 1) % 2 == 1, 1.0, -1.0)
        lam2, z1, eps = (np.asarray(a, float)[..., None]
                         for a in (lambda_squared, mass_ratio, strain))

        def function(eta):
            beta = 1.0 / eps
            sin, cos = np.sin(eta), np.cos(eta)
            eta_squared = eta * eta
            out_of_plane = cos - z1 * eta * sin
            out_of_plane_slope = -(1.0 + z1) * sin - z1 * eta * cos
            stretching = eta * cos - sin - z1 * eta_squared * sin + 2.0 * z1 * eta * (1.0 - cos)
            stretching_slope = -eta * sin - z1 * eta_squared * cos + 2.0 * z1 * (1.0 - cos)
            axial = beta - z1 * eta_squared
            coupling = z1 * lam2
            return (eta * axial * out_of_plane + coupling * stretching,
                    (beta - 3.0 * z1 * eta_squared) * out_of_plane
                    + eta * axial * out_of_plane_slope + coupling * stretching_slope)

        with np.errstate(divide="ignore"):
            axial_eta = np.sqrt(1.0 / (eps * z1))
        below, above = brackets <= axial_eta, lower >= axial_eta
        end = np.where(below, brackets, lower)
        value, slope = function(end)
        with np.errstate(divide="ignore", invalid="ignore"):
            stepped = end - value / slope
        guess = np.where(below | above, stepped, axial_eta)
        guess = np.where(np.isfinite(guess), guess, 0.5 * (lower + brackets))
        return cls.bracketed_newton(function, lower, brackets, sign, guess=guess)


def _head_in_plane(lambda_squared, mass_ratio, strain, count, out_of_plane):
    return _Head.in_plane(lambda_squared, mass_ratio, strain, count, out_of_plane)


def _head_out_of_plane(mass_ratio, count):
    return _Head.out_of_plane(mass_ratio, count)


def _analyses(model, bands=BANDS, speeds=SPEEDS, mode_count=10):
    """(system name, system, speed, settings, analysis) for every feasible case."""
    for name, system in SYSTEMS.items():
        for speed in speeds:
            for band in bands:
                settings = AnalysisSettings(model=model, mode_count=mode_count, band=band)
                try:
                    yield name, system, speed, settings, analyze(system, speed, 0.0, settings)
                except InfeasibleSystemError:
                    continue


# ----------------------------------------------------------- windowed screen = full screen
@pytest.mark.parametrize("model", ("taut", "variable_tension"))
def test_screen_equals_the_full_list_screen(model):
    """Every field, bit for bit: the roots of modes= and count= are the same numbers."""
    compared = set()
    speeds = SPEEDS if model == "taut" else (0.0, 1e-6, 0.3, 1.0, 2.0)
    for name, system in SYSTEMS.items():
        for speed in speeds:
            for band in BANDS if model == "taut" else (0.05, 0.5):
                settings = AnalysisSettings(model=model, mode_count=10, band=band)
                try:
                    result = analyze(system, speed, 0.0, settings)
                except InfeasibleSystemError:
                    continue
                sources, in_plane_hz, out_of_plane_hz = _full_lists(system, speed, settings)
                expected = _full_list_screen(sources, in_plane_hz, out_of_plane_hz, band)
                assert result.shedding == expected, (name, speed, band)
                compared |= {(item.source, item.direction, item.classification)
                             for item in expected}
    # both sources and directions, and every class, were compared
    assert {(s, d) for s, d, _ in compared} == {(s, d) for s in ("cable", "buoy")
                                                for d, _, _ in DIRECTIONS}
    assert {c for *_, c in compared} == set(CLASSIFICATIONS)


@pytest.mark.parametrize("strouhal", (0.12, 0.3))
def test_screen_equals_the_full_list_screen_for_other_strouhal_numbers(strouhal):
    for speed in (0.02, 0.4, 1.1, 2.6):
        for band in (0.05, 0.25):
            settings = AnalysisSettings(model="taut", mode_count=6, band=band,
                                        strouhal_cable=strouhal, strouhal_buoy=1.5 * strouhal)
            result = analyze(TABLE1, speed, 0.0, settings)
            expected = _full_list_screen(*_full_lists(TABLE1, speed, settings), band)
            assert result.shedding == expected, (speed, band)


def test_published_frequencies_equal_the_head_solvers():
    """<= 1e-12 relative to the root solvers of commit f096726, both models."""
    for model, speeds in (("taut", SPEEDS), ("variable_tension", (0.0, 1e-6, 0.3, 1.0, 2.3))):
        for name, system, speed, settings, result in _analyses(model, (0.2,), speeds):
            if model == "taut":
                _, in_plane_hz, out_of_plane_hz = _full_lists(
                    system, speed, settings, _head_out_of_plane, _head_in_plane)
            else:
                with pytest.MonkeyPatch.context() as patch:
                    patch.setattr(variable_tension, "bracketed_newton", _Head.bracketed_newton)
                    patch.setattr(variable_tension, "out_of_plane_eigenvalues",
                                  lambda z1, count: _Head.out_of_plane(z1, count))
                    _, in_plane_hz, out_of_plane_hz = _full_lists(system, speed, settings)
            count = settings.mode_count
            for family, code, head in (("in_plane", result.in_plane_hz, in_plane_hz[:count]),
                                       ("out_of_plane", result.out_of_plane_hz,
                                        out_of_plane_hz[:count])):
                difference = np.abs(code / head - 1.0)
                if model == "taut" and family == "in_plane" and system.mass_ratio > 20.0:
                    # The in-plane pendulum root of a heavy buoy, eta ~ 1/sqrt(z1), is fixed by
                    # Q(eta) ~ eta^3, whose terms cancel: old and new solvers stop at different
                    # points of its rounding band (each within 4e-12 of the exact root at
                    # z1 = 100, against a 40-digit solve).
                    _record(f"published {model} in_plane mode 1, z1 = 100, vs f096726",
                            difference[0])
                    assert difference[0] <= 1e-11, (model, name, speed)
                    difference = difference[1:]
                _record(f"published {model} {family} vs f096726", difference.max())
                assert difference.max() <= 1e-12, (model, name, speed, family)


def test_screen_equals_the_head_solvers_full_list_screen():
    """The classes and mode numbers of the old computation, end to end (taut)."""
    for name, system, speed, settings, result in _analyses("taut"):
        sources, in_plane_hz, out_of_plane_hz = _full_lists(
            system, speed, settings, _head_out_of_plane, _head_in_plane)
        for item, old in zip(result.shedding,
                             _full_list_screen(sources, in_plane_hz, out_of_plane_hz,
                                               settings.band)):
            assert (item.band_modes, item.nearest_mode, item.classification) \
                == (old.band_modes, old.nearest_mode, old.classification), (name, speed)
            for field in ("nearest_hz", "frequency_ratio", "reduced_velocity"):
                new_value, old_value = getattr(item, field), getattr(old, field)
                if old_value:
                    difference = abs(new_value / old_value - 1.0)
                    _record(f"screen {field} vs f096726", difference)
                    assert difference <= 1e-12


# ----------------------------------------------------------- analyze_batch = analyze
def _assert_same(batch, single, where):
    """Equal values (floats to 1e-12 relative, the rest exactly) of the same types and shapes."""
    assert type(batch) is type(single), where
    if isinstance(single, np.ndarray):
        assert batch.shape == single.shape and batch.dtype == single.dtype, where
        np.testing.assert_allclose(batch, single, rtol=1e-12, atol=0.0, err_msg=where)
        if single.size:
            _record("analyze_batch vs analyze, arrays", np.max(np.abs(
                batch - single) / np.maximum(np.abs(single), 1e-300)))
    elif isinstance(single, float):
        assert batch == pytest.approx(single, rel=1e-12, abs=0.0), where
        if single:
            _record("analyze_batch vs analyze, floats", abs(batch / single - 1.0))
    elif isinstance(single, tuple):
        assert len(batch) == len(single), where
        for index, (b, s) in enumerate(zip(batch, single)):
            _assert_same(b, s, f"{where}[{index}]")
    elif dataclasses.is_dataclass(single) and not isinstance(single, type) \
            and not isinstance(single, (SystemParameters, AnalysisSettings)):
        for field in dataclasses.fields(single):
            _assert_same(getattr(batch, field.name), getattr(single, field.name),
                         f"{where}.{field.name}")
    else:
        assert batch == single, where


def _currents(count, seed, top=3.0):
    rng = np.random.default_rng(seed)
    speed = rng.uniform(0.0, top, count)
    heading = rng.uniform(-math.pi, math.pi, count)
    east, north = speed * np.cos(heading), speed * np.sin(heading)
    east[:3], north[:3] = 0.0, 0.0                     # zero current
    east[3:8], north[3:8] = east[20], north[20]         # exact duplicates
    east[8], north[8] = 1.0, 0.0                        # Table 1 at 1 m/s
    east[9], north[9] = -0.0, 1e-7                      # tiny
    return east, north


@pytest.mark.parametrize("system_name,mode_count,band", [("table1", 10, 0.2),
                                                         ("table1", 6, 0.05),
                                                         ("heavy", 12, 0.5)])
def test_batch_equals_analyze(system_name, mode_count, band):
    system = SYSTEMS[system_name]
    settings = AnalysisSettings(model="taut", mode_count=mode_count, band=band)
    east, north = _currents(520, seed=mode_count)
    results = analyze_batch(system, east, north, settings)
    assert isinstance(results, list) and len(results) == len(east)
    for index, (e, n, result) in enumerate(zip(east, north, results)):
        single = analyze(system, float(e), float(n), settings)
        assert result.system is system and result.settings is settings
        _assert_same(result, single, f"current {index}")
        np.testing.assert_allclose(result.shape_enu, single.shape_enu, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(result.anchor_load_enu, single.anchor_load_enu, rtol=1e-12)
    # duplicates give equal, separate results
    assert results[3] is not results[4]
    _assert_same(results[3], results[20], "duplicate")


def test_batch_takes_lists_and_single_currents():
    settings = AnalysisSettings(model="taut", mode_count=6)
    assert analyze_batch(TABLE1, [], [], settings) == []
    (result,) = analyze_batch(TABLE1, [0.4], [-0.3], settings)
    _assert_same(result, analyze(TABLE1, 0.4, -0.3, settings), "one current")


def test_variable_tension_batch_equals_analyze():
    settings = AnalysisSettings(model="variable_tension", mode_count=6)
    east, north = [0.0, 0.7, 0.7, 1.4], [0.0, 0.2, 0.2, -0.5]
    for e, n, result in zip(east, north, analyze_batch(TABLE1, east, north, settings)):
        _assert_same(result, analyze(TABLE1, e, n, settings), "variable_tension")


# ----------------------------------------------------------- errors
@pytest.mark.parametrize("model", ("taut", "variable_tension"))
@pytest.mark.parametrize("east,north,bad", [((0.5, math.nan, 1.0), (0.0, 0.0, 0.0), 1),
                                            ((0.5, 1.0, 0.2), (0.0, 0.0, math.inf), 2),
                                            ((0.5, 8.0, 0.2), (0.0, 7.0, 0.0), 1)])
def test_invalid_currents_name_their_index(model, east, north, bad):
    settings = AnalysisSettings(model=model, mode_count=6)
    with pytest.raises(ParameterError, match=f"^current {bad}: "):
        analyze_batch(TABLE1, east, north, settings)
    with pytest.raises(ParameterError):
        analyze(TABLE1, east[bad], north[bad], settings)


@pytest.mark.parametrize("model", ("taut", "variable_tension"))
def test_a_current_that_grounds_the_cable_names_its_index(model):
    weak = SystemParameters(buoy=BuoyParameters(mass=20.0, volume=0.06))
    settings = AnalysisSettings(model=model, mode_count=6)
    east = [0.5, 1.0, 0.3, 2.6, 0.7, 3.0]          # 2.6 and 3.0 m/s lay the cable down
    with pytest.raises(InfeasibleSystemError, match="^current 3: ") as batch_error:
        analyze_batch(weak, east, [0.0] * len(east), settings)
    with pytest.raises(InfeasibleSystemError) as single_error:
        analyze(weak, 2.6, 0.0, settings)
    assert str(batch_error.value) == f"current 3: {single_error.value}"
    # the others, one by one, as the caller then does
    for e in (0.5, 1.0, 0.3, 0.7):
        analyze(weak, e, 0.0, settings)


def test_an_infeasible_system_raises_as_analyze():
    sinker = SystemParameters(buoy=BuoyParameters(mass=200.0, volume=0.2))
    settings = AnalysisSettings(model="taut")
    with pytest.raises(InfeasibleSystemError) as batch_error:
        analyze_batch(sinker, [0.1, 0.2], [0.0, 0.0], settings)
    with pytest.raises(InfeasibleSystemError) as single_error:
        analyze(sinker, 0.1, 0.0, settings)
    assert str(batch_error.value) == str(single_error.value)


@pytest.mark.parametrize("east,north", [([0.1, 0.2], [0.0]), ([[0.1]], [[0.0]]),
                                        (0.1, 0.0), (["a"], [0.0])])
def test_malformed_current_arrays(east, north):
    with pytest.raises(ParameterError):
        analyze_batch(TABLE1, east, north, AnalysisSettings(model="taut"))


# ----------------------------------------------------------- construction without __init__
@pytest.mark.parametrize("cls", (analysis.Analysis, Equilibrium, ClosedFormComparison,
                                 ModalParameters, SheddingAssessment))
def test_frozen_instance_is_the_dataclass_init_builds(cls):
    """frozen_instance is only valid for frozen dataclasses without __post_init__ or slots."""
    params = cls.__dataclass_params__
    assert params.frozen and not hasattr(cls, "__post_init__") and "__slots__" not in vars(cls)
    values = {field.name: index for index, field in enumerate(dataclasses.fields(cls))}
    built = frozen_instance(cls, dict(values))
    assert built == cls(**values) and hash(built) == hash(cls(**values))
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(built, next(iter(values)), -1)
