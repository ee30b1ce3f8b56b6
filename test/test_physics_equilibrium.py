"""Equilibrium (section 3) against an independent DOP853 integration and the paper's claims.

The reference (``fe_reference.EquilibriumReference``) integrates eqs (15)-(16)
written from the force balance of a cable element (``dP/dS = m_e g sin(theta)``,
``P dtheta/dS = m_e g cos(theta) + q sin(theta)|sin(theta)|`` with
``q = rho_f C_D D V^2 / 2``, the normal drag ``q sin^2(theta)`` on
``(sin, -cos)``), together with the stretched shape, by scipy's DOP853 at
rtol 1e-12.  The closed form (17)-(20) is re-implemented by direct
quadrature of the drag along the linearised angle (17).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson, quad
from scipy.optimize import brentq

from fe_reference import EquilibriumReference as Reference
from cable_buoy_ros.physics import (AnalysisSettings, InfeasibleSystemError, SystemParameters,
                                    analyze, closed_form_equilibrium, compare_closed_form,
                                    solve_equilibrium)

TABLE1 = SystemParameters()


def _with(system=TABLE1, **changes):
    cable = {k[6:]: v for k, v in changes.items() if k.startswith("cable_")}
    buoy = {k[5:]: v for k, v in changes.items() if k.startswith("buoy_")}
    return replace(system, cable=replace(system.cable, **cable),
                   buoy=replace(system.buoy, **buoy))


def _weight_ratio_volume(system, ratio):
    """Buoy volume giving (rho_f V_B g - M g) = ratio * m_e g L."""
    weight = system.cable_wet_weight_per_length * system.cable.length
    return (ratio * weight / system.gravity + system.buoy.mass) / system.water_density


@pytest.fixture(scope="module")
def references():
    return {speed: Reference(TABLE1, speed) for speed in (0.0, 0.25, 0.5, 1.0, 2.0, 3.0, 4.0)}


def _closed_form_by_quadrature(system, speed, arc):
    """Eqs (17)-(20) evaluated with numerical quadrature instead of the printed integrals.

    theta_a(S) = theta^L - R (L - S) between theta^L = atan((B-W)/H) and
    theta^0 = atan(((B-W) - m_e g L)/(H + q L)); horizontal and vertical force of
    the cable above S (eqs 18, 19) with the normal drag q sin^2 theta_a on (sin, -cos);
    P^2 from d(P^2)/dS = 2 m_e g (P sin theta) with the vertical force of (19) (eq 20).
    """
    ref = Reference(system, speed)        # only its constants
    length, weight, q, h, bw = ref.length, ref.weight, ref.q, ref.buoy_drag, ref.net_buoyancy
    top = math.atan2(bw, h)
    bottom = math.atan2(bw - weight * length, h + q * length)
    slope = (top - bottom) / length

    def linear(x):
        return top - slope * (length - x)

    fine = np.linspace(0.0, length, 4001)
    sin_a, cos_a = np.sin(linear(fine)), np.cos(linear(fine))
    above = lambda values: cumulative_simpson(values[::-1], x=fine, initial=0.0)[::-1]  # noqa
    horizontal = h + q * above(sin_a**3)
    vertical = bw - weight * (length - fine) - q * above(sin_a**2 * cos_a)
    tension = np.sqrt(bw**2 + h**2 - 2 * weight * above(vertical))
    angle = np.arctan2(vertical, horizontal)
    return np.interp(arc, fine, tension), np.interp(arc, fine, angle)


# ----------------------------------------------------------- numerical equilibrium
# refused: the curvature at the buoy times the interval is 1.37 to 22 rad (the lowest
# frequencies were 2e-3 to 0.9 off those of 512 intervals, the buoy 0.09 to 5 % of L away);
# the 5 m cable's buoyancy, 4 MN, stretches Table 1's EA by 131 % in slack water already
FAR_MORE_BUOYANT_REFUSED = {(500.0, 0.5, 3.0): "rad over one interval",
                            (1.0, 1.5, 3.0): "rad over one interval",
                            (500.0, 5.0, 0.5): "strain P/EA reaches 1.31",
                            (500.0, 5.0, 1.5): "strain P/EA reaches 1.31",
                            (500.0, 5.0, 3.0): "strain P/EA reaches 1.31"}


@pytest.mark.parametrize("density, diameter", [(900.0, 0.15), (500.0, 0.5), (500.0, 5.0),
                                               (1.0, 1.5)])
@pytest.mark.parametrize("speed", (0.5, 1.5, 3.0))
def test_a_cable_far_more_buoyant_than_the_buoy_matches_dop853(density, diameter, speed):
    """A cable whose buoyancy is up to 3500 times the buoy's net buoyancy turns within
    centimetres of the buoy; 32 RK4 steps diverged there (anchor angles of 1131 deg, NaN
    frequencies), substeps that turn it by at most MAX_STEP_TURN follow DOP853.  Where the
    bend is sharper than the grid holds (MAX_INTERVAL_TURN), or the cable stretches past
    MAX_STRAIN, the equilibrium is refused."""
    system = _with(cable_density=density, cable_diameter=diameter)
    assert -system.cable_wet_weight_per_length * system.cable.length \
        > 0.7 * system.net_buoyancy
    if (density, diameter, speed) in FAR_MORE_BUOYANT_REFUSED:
        with pytest.raises(InfeasibleSystemError,
                           match=FAR_MORE_BUOYANT_REFUSED[density, diameter, speed]):
            solve_equilibrium(system, speed)
        return
    ref = Reference(system, speed)
    eq = solve_equilibrium(system, speed)
    arc = eq.arc_length
    assert len(arc) == 33
    assert np.max(np.abs(eq.tension / ref.tension(arc) - 1)) < 1e-7
    assert np.max(np.abs(eq.angle - ref.angle(arc))) < 1e-6
    # statics: the horizontal force is the drag's, downstream, so 0 < theta <= 90 deg
    assert np.all((eq.angle > 0) & (eq.angle <= math.pi / 2))


def test_table1_takes_one_rk4_step_per_interval_up_to_3_4_m_s(monkeypatch):
    """The substeps change nothing where the cable turns little: the solver integrates
    Table 1 in one RK4 step per interval up to 3.4 m/s (its MoorDyn validation goes to
    2 m/s), two from 3.5 m/s, for one speed and for a vectorised sweep alike."""
    from cable_buoy_ros.physics import equilibrium
    taken = []
    integrate = equilibrium._integrate

    def counting(*args):
        taken.append(args[-1])            # substeps per interval
        return integrate(*args)

    monkeypatch.setattr(equilibrium, "_integrate", counting)
    for speed in np.linspace(0.0, 3.4, 35):
        solve_equilibrium(TABLE1, float(speed))
    solve_equilibrium(TABLE1, np.linspace(0.0, 3.4, 35))
    assert taken == [1] * 36
    taken.clear()
    solve_equilibrium(TABLE1, 3.5)
    solve_equilibrium(TABLE1, np.array([1.0, 3.5]))
    assert taken == [2, 1, 2]


def _buoy_of_volume(volume):
    """Table 1's cable made neutrally buoyant, under a 2 cm buoy of no mass."""
    return _with(cable_density=1025.0, buoy_mass=0.0, buoy_diameter=0.02, buoy_volume=volume)


@pytest.mark.parametrize("speed, volumes, refused", [
    (2.0, (0.1, 0.03, 0.01), (0.003, 0.001)),
    (5.0, (0.5, 0.1), (0.03, 0.01, 3e-4))])
def test_a_bend_sharper_than_the_grid_is_refused_and_what_is_kept_converges(
        speed, volumes, refused, monkeypatch):
    """Ever weaker buoys on a neutrally buoyant cable: the cable's turn draws into the
    interval next to the buoy.  Past MAX_INTERVAL_TURN (0.6 rad over one interval) the shape
    and the models' interpolation between nodes fail: positions off by up to 14 % of L (a
    buoy farther from the anchor than the cable is long), frequencies by a factor 40 and more
    (a 512-interval grid's against the 32 of every analysis).  Those are refused; the lowest
    three frequencies of each model kept are within 1e-4 of 512 intervals'."""
    from cable_buoy_ros.physics import analysis, equilibrium

    for volume in refused:
        with pytest.raises(InfeasibleSystemError, match="rad over one interval"):
            solve_equilibrium(_buoy_of_volume(volume), speed)
    solve = equilibrium.solve_equilibrium
    for volume in volumes:
        system = _buoy_of_volume(volume)
        for model in ("variable_tension", "full"):
            settings = AnalysisSettings(model=model, mode_count=3)
            monkeypatch.setattr(analysis, "solve_equilibrium", solve)
            grid = analyze(system, speed, 0.0, settings)
            monkeypatch.setattr(analysis, "solve_equilibrium",
                                lambda system, speed: solve(system, speed, steps=512))
            fine = analyze(system, speed, 0.0, settings)
            for family in ("in_plane_hz", "out_of_plane_hz"):
                error = np.max(np.abs(getattr(grid, family) / getattr(fine, family) - 1))
                assert error <= 1e-4, (volume, model, family, error)


def test_a_cable_stretched_past_the_strain_of_any_rope_is_refused():
    """MAX_STRAIN (0.3): a soft cable under Table 1's buoy is refused for its slack-water
    strain by the parameter check (EA = 2000 N: 0.57, where the full model's damping ratios
    went negative elsewhere), and by the equilibrium where the current's drag on the buoy
    adds tension past it."""
    from cable_buoy_ros.physics import MAX_STRAIN
    net = TABLE1.net_buoyancy
    with pytest.raises(InfeasibleSystemError, match=r"in slack water .* strain P/EA reaches 0.57"):
        _with(cable_axial_stiffness=2000.0).check_feasible()
    soft = _with(cable_axial_stiffness=net / (0.98 * MAX_STRAIN))
    soft.check_feasible()
    slack = solve_equilibrium(soft, 0.0)
    assert np.max(slack.tension) / soft.cable.axial_stiffness == pytest.approx(0.98 * MAX_STRAIN)
    # at 2 m/s the buoy's drag (about 230 N) raises its tension by 2 %: 0.3005
    assert math.hypot(net, soft.buoy_drag(2.0)) / soft.cable.axial_stiffness > MAX_STRAIN
    with pytest.raises(InfeasibleSystemError, match="at current speed 2 m/s .* strain"):
        solve_equilibrium(soft, 2.0)
    with pytest.raises(InfeasibleSystemError, match="at current speed 2 m/s .* strain"):
        analyze(soft, 2.0, 0.0, AnalysisSettings(model="full"))


def test_a_buoyant_cable_under_an_almost_weightless_buoy(monkeypatch):
    """Net buoyancy 5e-6 N under a buoyant cable: the bound on the turn asked 2.3 million RK4
    steps an interval (two minutes an analysis, in slack water too).  Capped, slack water
    is the straight vertical cable it is; any current bends the cable within micrometres of
    the buoy, which the grid cannot hold: refused."""
    from cable_buoy_ros.physics import equilibrium
    system = _with(cable_density=500.0, buoy_mass=0.0, buoy_volume=0.0, buoy_diameter=0.001)
    assert 0 < system.net_buoyancy < 1e-5
    taken = []
    integrate = equilibrium._integrate

    def counting(*args):
        taken.append(args[-1])
        return integrate(*args)

    monkeypatch.setattr(equilibrium, "_integrate", counting)
    upright = solve_equilibrium(system, 0.0)
    assert taken == [equilibrium.MAX_SUBSTEPS]
    assert np.all(upright.angle == math.pi / 2)
    assert np.max(np.abs(upright.horizontal)) < 1e-9
    stretch = np.cumsum(np.r_[0.0, 0.5 * (upright.tension[1:] + upright.tension[:-1])
                              * np.diff(upright.arc_length)]) / system.cable.axial_stiffness
    assert np.allclose(upright.vertical, upright.arc_length + stretch, rtol=0, atol=1e-9)
    for speed in (1e-3, 0.1, 1.0):
        with pytest.raises(InfeasibleSystemError, match="too small against the load"):
            solve_equilibrium(system, speed)


def test_a_diverged_capped_integration_is_a_bend_not_the_seabed():
    """An edge scan's 793 m, 1.6 m thick line of 41 kg/m^3 in water of 463 kg/m^3 under a
    1 L buoy, at 5 m/s: the capped RK4 diverged, and the refusal read "reaches the seabed
    (anchor angle -5e+03 deg)"; it is the bend's."""
    system = _with(cable_length=793.0, cable_diameter=1.616, cable_density=40.78,
                   cable_added_mass_coefficient=0.0, cable_normal_drag_coefficient=0.02,
                   buoy_mass=0.0, buoy_diameter=1.4, buoy_volume=0.00106,
                   buoy_drag_coefficient=0.0)
    system = replace(system, water_density=462.6, gravity=0.1315)
    with pytest.raises(InfeasibleSystemError, match="bends by more than 0.1 rad"):
        solve_equilibrium(system, 5.0)
    with pytest.raises(InfeasibleSystemError, match="bends by more than 0.1 rad"):
        solve_equilibrium(system, np.array([5.0, 5.0]))


@pytest.mark.parametrize("speed", (0.0, 0.25, 0.5, 1.0, 2.0, 3.0, 4.0))
def test_numerical_equilibrium_matches_dop853(speed, references):
    ref = references[speed]
    eq = solve_equilibrium(TABLE1, speed)
    arc = eq.arc_length
    assert arc[0] == 0.0 and arc[-1] == TABLE1.cable.length
    tension_error = np.max(np.abs(eq.tension / ref.tension(arc) - 1))
    angle_error = np.max(np.abs(eq.angle / ref.angle(arc) - 1))
    curvature_error = np.max(np.abs(eq.curvature / ref.curvature(arc) - 1))
    x, z = ref.position(arc)
    position_error = max(np.max(np.abs(eq.horizontal - x)), np.max(np.abs(eq.vertical - z)))
    # the shape is a trapezoidal integral on the RK4 grid: its error bound L h^2/12 max|f''|
    # for f = (1 + P/EA)(cos, sin)(theta)
    fine = np.linspace(0.0, TABLE1.cable.length, 4001)
    stretch = 1 + ref.tension(fine) / ref.stiffness
    step = arc[1] - arc[0]
    bound = max(np.max(np.abs(np.gradient(np.gradient(stretch * f(ref.angle(fine)), fine),
                                          fine))) for f in (np.cos, np.sin)) \
        * TABLE1.cable.length * step**2 / 12
    print(f"\nV = {speed}: tension {tension_error:.1e}, angle {angle_error:.1e}, curvature "
          f"{curvature_error:.1e}, position {position_error:.1e} m (trapezoid bound "
          f"{bound:.1e} m)")
    assert tension_error < 1e-7 and angle_error < 1e-6 and curvature_error < 1e-6
    assert position_error <= 1.05 * bound + 1e-12
    assert position_error < 1e-2
    assert eq.tension_at_buoy == pytest.approx(math.hypot(ref.net_buoyancy, ref.buoy_drag),
                                               rel=1e-14)
    assert float(eq.buoy_drag) == pytest.approx(ref.buoy_drag, rel=1e-14)


def test_vertical_cable_without_current():
    eq = solve_equilibrium(TABLE1, 0.0)
    closed = closed_form_equilibrium(TABLE1, 0.0)
    weight = TABLE1.cable_wet_weight_per_length
    expected = TABLE1.net_buoyancy - weight * (TABLE1.cable.length - eq.arc_length)
    for result in (eq, closed):
        for array in (result.tension, result.angle, result.curvature, result.horizontal,
                      result.vertical):
            assert np.all(np.isfinite(array))
        np.testing.assert_allclose(result.tension, expected, rtol=1e-13)
        np.testing.assert_allclose(result.angle, math.pi / 2, rtol=1e-13)
        np.testing.assert_allclose(result.horizontal, 0.0, atol=1e-12)
        np.testing.assert_allclose(result.curvature, 0.0, atol=1e-15)
    # vertical position includes the elastic stretch: int (1 + P/EA) dS
    stretch = TABLE1.cable.length + np.trapezoid(expected, eq.arc_length) \
        / TABLE1.cable.axial_stiffness
    assert float(eq.vertical[-1]) == pytest.approx(stretch, rel=1e-12)
    comparison = compare_closed_form(TABLE1, eq)
    assert comparison.valid and comparison.angle_deviation < 1e-12 \
        and comparison.tension_deviation < 1e-12


# ----------------------------------------------------------- closed form (17)-(20)
@pytest.mark.parametrize("speed", (0.25, 0.5, 1.0, 2.0, 4.0))
def test_closed_form_implements_eqs_17_to_20(speed):
    closed = closed_form_equilibrium(TABLE1, speed)
    tension, angle = _closed_form_by_quadrature(TABLE1, speed, closed.arc_length)
    np.testing.assert_allclose(closed.tension, tension, rtol=1e-9)
    np.testing.assert_allclose(closed.angle, angle, rtol=1e-9)


@pytest.fixture(scope="module")
def closed_form_deviations(references):
    """Largest relative deviation of the closed form from DOP853 along the cable."""
    arc = np.linspace(0.0, TABLE1.cable.length, 801)
    deviations = {}
    for speed in (0.5, 1.0, 2.0):
        ref = references[speed]
        tension, angle = _closed_form_by_quadrature(TABLE1, speed, arc)
        deviations[speed] = (np.max(np.abs(angle / ref.angle(arc) - 1)),
                             np.max(np.abs(tension / ref.tension(arc) - 1)))
    print("\nclosed form vs DOP853 (R_w = 5): V -> (angle, tension) max relative deviation")
    for speed, (a, t) in deviations.items():
        print(f"  {speed:4.1f} m/s: {a:.2e}  {t:.2e}")
    return deviations


def test_paper_claim_closed_form_accurate_at_1_m_per_s(closed_form_deviations):
    """Section 3: R_w = 5, V = 1 m/s: within 2 % in angle and 0.4 % in tension at every S."""
    angle, tension = closed_form_deviations[1.0]
    assert angle < 0.02 and tension < 0.004
    angle, tension = closed_form_deviations[0.5]
    assert angle < 0.02 and tension < 0.004
    comparison = compare_closed_form(TABLE1, solve_equilibrium(TABLE1, 1.0))
    assert comparison.valid
    assert comparison.weight_ratio == pytest.approx(5.0, rel=1e-9)
    # the code's deviations (on its grid) are those of the independent computation
    assert comparison.angle_deviation == pytest.approx(closed_form_deviations[1.0][0], rel=0.05)
    assert comparison.tension_deviation == pytest.approx(closed_form_deviations[1.0][1],
                                                         rel=0.05)


def test_closed_form_breaks_down_at_2_m_per_s(closed_form_deviations):
    angle, tension = closed_form_deviations[2.0]
    assert angle > 0.02
    comparison = compare_closed_form(TABLE1, solve_equilibrium(TABLE1, 2.0))
    assert not comparison.valid
    assert comparison.angle_deviation > 0.02
    assert comparison.angle_deviation == pytest.approx(angle, rel=0.05)
    assert comparison.tension_deviation == pytest.approx(tension, rel=0.05)


def test_closed_form_validity_requires_weight_ratio_above_two():
    """Eq (21): even an accurate closed form is not declared valid when R_w <= 2."""
    system = _with(buoy_volume=_weight_ratio_volume(TABLE1, 1.9))
    assert system.weight_ratio == pytest.approx(1.9, rel=1e-9)
    comparison = compare_closed_form(system, solve_equilibrium(system, 0.0))
    assert comparison.angle_deviation < 1e-12 and not comparison.valid


# ----------------------------------------------------------- failures
@pytest.mark.parametrize("ratio", (0.2, 0.999, 1.0 - 1e-9))
def test_infeasible_buoy_raises_clear_error(ratio):
    system = _with(buoy_volume=_weight_ratio_volume(TABLE1, ratio))
    assert system.weight_ratio == pytest.approx(ratio, rel=1e-12)
    for call in (lambda: solve_equilibrium(system, 1.0), lambda: closed_form_equilibrium(
            system, 1.0), lambda: analyze(system, 1.0)):
        with pytest.raises(InfeasibleSystemError) as error:
            call()
        message = str(error.value)
        assert "net buoyancy" in message and "weight" in message and "R_w" in message


def test_just_feasible_buoy_holds_a_vertical_cable():
    """Just above R_w = 1 the vertical cable is still taut, with almost no anchor tension."""
    system = _with(buoy_volume=_weight_ratio_volume(TABLE1, 1.0 + 1e-6))
    eq = solve_equilibrium(system, 0.0)
    weight = system.cable_wet_weight_per_length * system.cable.length
    assert float(eq.tension_at_anchor) == pytest.approx(1e-6 * weight, rel=1e-6)


@pytest.fixture(scope="module")
def seabed_system():
    """R_w = 1.5: find the current where the anchor angle reaches 0 (DOP853)."""
    system = _with(buoy_volume=_weight_ratio_volume(TABLE1, 1.5))
    critical = brentq(lambda v: Reference(system, v).angle(0.0), 0.5, 2.0, xtol=1e-10)
    return system, critical


def test_current_that_lays_the_cable_on_the_seabed_raises(seabed_system):
    system, critical = seabed_system
    assert 1.0 < critical < 2.0
    eq = solve_equilibrium(system, 0.98 * critical)
    assert 0 < eq.angle_at_anchor < 0.05
    with pytest.raises(InfeasibleSystemError, match="seabed"):
        solve_equilibrium(system, 1.02 * critical)
    with pytest.raises(InfeasibleSystemError, match="seabed"):
        solve_equilibrium(system, np.array([0.5, 1.02 * critical]))
    with pytest.raises(InfeasibleSystemError, match="seabed"):
        analyze(system, 1.02 * critical)


# ----------------------------------------------------------- sweep and balance
def test_vectorised_sweep_equals_single_speeds():
    speeds = np.array([0.0, 0.1, 0.5, 1.0, 1.7, 2.0, 3.3, 5.0])
    sweep = solve_equilibrium(TABLE1, speeds)
    closed = closed_form_equilibrium(TABLE1, speeds)
    comparison = compare_closed_form(TABLE1, sweep)
    assert sweep.tension.shape == (speeds.size, sweep.arc_length.size)
    for i, speed in enumerate(speeds):
        single = solve_equilibrium(TABLE1, float(speed))
        for name in ("tension", "angle", "curvature", "horizontal", "vertical"):
            np.testing.assert_allclose(getattr(sweep, name)[i], getattr(single, name),
                                       rtol=1e-12, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(closed.tension[i],
                                   closed_form_equilibrium(TABLE1, float(speed)).tension,
                                   rtol=1e-12)
        one = compare_closed_form(TABLE1, single)
        assert comparison.valid[i] == one.valid
        assert comparison.angle_deviation[i] == pytest.approx(one.angle_deviation, rel=1e-9,
                                                              abs=1e-15)


@pytest.mark.parametrize("speed", (0.0, 0.5, 1.0, 2.0, 4.0))
def test_global_force_balance(speed, references):
    """Anchor reaction + buoy forces + cable weight + cable drag = 0 on the whole cable."""
    ref = references[speed]
    analysis = analyze(TABLE1, speed, 0.0, AnalysisSettings(model="taut"))
    on_anchor = analysis.anchor_load_enu                        # force of the cable on the anchor
    buoy = np.array([ref.buoy_drag, 0.0, ref.net_buoyancy])
    weight = np.array([0.0, 0.0, -ref.weight * ref.length])
    drag_x = quad(lambda s: ref.q * math.sin(ref.angle(s))**3, 0, ref.length, epsabs=1e-12)[0]
    drag_z = quad(lambda s: -ref.q * math.sin(ref.angle(s))**2 * math.cos(ref.angle(s)), 0,
                  ref.length, epsabs=1e-12)[0]
    residual = -on_anchor + buoy + weight + np.array([drag_x, 0.0, drag_z])
    assert np.max(np.abs(residual)) < 1e-6 * ref.tension(ref.length)
    # a current to the north rotates the same load into north
    rotated = analyze(TABLE1, 0.0, speed, AnalysisSettings(model="taut")).anchor_load_enu
    np.testing.assert_allclose(rotated, [0.0, on_anchor[0], on_anchor[2]], atol=1e-9)


# ----------------------------------------------------------- MoorPy
def _moorpy_system(system, speed, buoy_guess, line_drag):
    import moorpy as mp

    ms = mp.System(depth=200.0, rho=system.water_density, g=system.gravity,
                   current=[speed, 0.0, 0.0])
    diameter = system.cable.diameter
    ms.lineTypes["cable"] = {
        "name": "cable", "input_d": diameter, "d_vol": diameter,
        "m": system.cable_mass_per_length, "EA": system.cable.axial_stiffness,
        "w": system.cable_wet_weight_per_length,
        "Cd": system.cable.normal_drag_coefficient if line_drag else 0.0, "CdAx": 0.0,
        "Ca": 1.0, "CaAx": 0.0, "MBL": 1e12, "cost": 0.0, "material": "cable"}
    ms.addPoint(1, [0.0, 0.0, -200.0])
    # the buoy: free point with its mass and volume, the buoy drag H as an external force
    ms.addPoint(0, [buoy_guess[0], 0.0, -200.0 + buoy_guess[1]], m=system.buoy.mass,
                v=system.buoy_displaced_volume, fExt=np.array([system.buoy_drag(speed), 0, 0]))
    ms.addLine(system.cable.length, "cable", nSegs=100, pointA=1, pointB=2)
    ms.initialize()
    ms.solveEquilibrium(tol=1e-7)
    return ms


@pytest.mark.parametrize("speed", (0.0, 0.5, 1.0, 2.0))
def test_moorpy_elastic_catenary_with_buoy_drag(speed):
    """With no cable drag (C_D = 0) eqs (15)-(16) are MoorPy's elastic catenary exactly."""
    pytest.importorskip("moorpy")
    system = _with(cable_normal_drag_coefficient=0.0)
    eq = solve_equilibrium(system, speed)
    ms = _moorpy_system(system, speed, (float(eq.buoy_offset[0]), float(eq.buoy_offset[1])),
                        line_drag=False)
    buoy = ms.pointList[1].r
    line = ms.lineList[0]
    ref = Reference(system, speed)
    x, z = ref.position(system.cable.length)
    # MoorPy and the DOP853 reference agree (two independent exact solutions) ...
    assert abs(buoy[0] - x) < 1e-5 and abs(buoy[2] + 200.0 - z) < 1e-5
    # ... and the code's anchor load and buoy position match them
    anchor = analyze(system, speed, 0.0, AnalysisSettings(model="taut")).anchor_load_enu
    np.testing.assert_allclose(line.fA, anchor, rtol=1e-6, atol=1e-6)   # MoorPy: force on end A
    assert abs(float(eq.buoy_offset[0]) - buoy[0]) < 2e-4
    assert abs(float(eq.buoy_offset[1]) - (buoy[2] + 200.0)) < 2e-4


# No MoorPy test with cable drag: MoorPy 1.3 cannot represent eq (16)'s current drag
# faithfully (Line.staticSolve sums the segment drags of the previous profile into one
# vector fCurrent and applies fCurrent/L as a *uniform* load combined with the weight, a
# catenary in a tilted plane, instead of the local normal drag q sin^2(theta(S)); for
# Table 1 its anchor load is 0.2 % off at 1 m/s and ~25 % off at 2 m/s).  The drag case is
# checked against the DOP853 reference above and MoorDyn's settled line (test_physics_full).


# ----------------------------------------------------------- Table 1
def test_table1_configuration():
    """R_w = 5 (Fig. 2) and z1 = M'/(m' L) from Table 1 and the 50 kg, 0.6 m buoy."""
    area = math.pi / 4 * 0.0155**2
    wet_weight = (4104.52 - 1025.0) * area * 9.81 * 40.0
    volume = (50.0 + 5.0 * (4104.52 - 1025.0) * area * 40.0) / 1025.0
    z1 = (50.0 + 0.5 * 1025.0 * volume) / ((4104.52 + 1.0 * 1025.0) * area * 40.0)
    assert TABLE1.weight_ratio == pytest.approx(5.0, abs=1e-9)
    assert (TABLE1.net_buoyancy - 5 * wet_weight) == pytest.approx(0.0, abs=1e-9)
    assert TABLE1.mass_ratio == pytest.approx(z1, rel=1e-12)
    assert z1 == pytest.approx(3.438067, abs=1e-6)
    # the shipped params file is the same system
    from cable_buoy_ros.monitor.params_file import load_params_file
    from cable_buoy_ros.physics import system_from_mapping

    config = Path(__file__).resolve().parents[1] / "config" / "table1.yaml"
    from_file = system_from_mapping({k: v for k, v in load_params_file(config).items()
                                     if k.startswith(("cable.", "buoy.", "water.", "gravity"))})
    assert from_file.weight_ratio == pytest.approx(5.0, abs=1e-9)
    assert from_file.mass_ratio == pytest.approx(z1, rel=1e-12)
