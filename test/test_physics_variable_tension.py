"""Variable-tension Ritz model (variable_tension.py) against independent references.

(a) uniform P and K: the taut roots; (b) an FE discretisation with P(S) and
K(S) from an independent DOP853 equilibrium; (c) Ritz basis convergence;
(d) how far the paper's taut model (P^L, K^L) is from it for Table 1, and a
physical explanation of the difference: the taut model evaluated with the
cable-averaged P and K predicts the variable-tension frequencies.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import fe_reference as fe
from cable_buoy_ros.physics import (SystemParameters, default_basis_size, in_plane_eigenvalues,
                                    modal_parameters, out_of_plane_eigenvalues,
                                    solve_equilibrium, variable_tension_eigenvalues)
from cable_buoy_ros.physics.equilibrium import Equilibrium
from dataclasses import replace

TABLE1 = SystemParameters()
COUNT = 10


def _uniform_equilibrium(system, tension, curvature, points=33):
    """A synthetic equilibrium with constant P and K (angle 0 makes dP/dS = 0 consistent)."""
    arc = np.linspace(0.0, system.cable.length, points)
    ones = np.ones_like(arc)
    return Equilibrium(speed=0.0, arc_length=arc, tension=tension * ones, angle=0.0 * ones,
                       curvature=curvature * ones, horizontal=arc.copy(), vertical=0.0 * arc,
                       buoy_drag=0.0)


@pytest.mark.parametrize("lam_over_pi", (0.0, 0.5, 2.0, 6.0, 12.0))
@pytest.mark.parametrize("buoy_mass", (50.0, 5.0, 2000.0))
def test_uniform_tension_reproduces_taut_roots(lam_over_pi, buoy_mass):
    system = replace(TABLE1, buoy=replace(TABLE1.buoy, mass=buoy_mass,
                                          volume=max(TABLE1.buoy.volume, 3.0 * buoy_mass / 1025)))
    tension = 1500.0
    stiffness = system.cable.axial_stiffness
    curvature = lam_over_pi * math.pi / system.cable.length * math.sqrt(tension / stiffness)
    in_plane, out_of_plane = variable_tension_eigenvalues(
        system, _uniform_equilibrium(system, tension, curvature), COUNT)
    lam2 = (curvature * system.cable.length)**2 * stiffness / tension
    assert lam2 == pytest.approx((lam_over_pi * math.pi)**2, rel=1e-12)
    taut_in = in_plane_eigenvalues(lam2, system.mass_ratio, tension / stiffness, count=COUNT)
    taut_out = out_of_plane_eigenvalues(system.mass_ratio, count=COUNT)
    np.testing.assert_allclose(out_of_plane, taut_out, rtol=1e-6)
    np.testing.assert_allclose(in_plane, taut_in, rtol=1e-6)
    # and the taut roots themselves are the FE's (independent of both codes)
    np.testing.assert_allclose(taut_in, fe.in_plane_eta(lam2, system.mass_ratio,
                                                        tension / stiffness, COUNT), rtol=1e-7)


# ----------------------------------------------------------- (b) against the FE
@pytest.fixture(scope="module")
def references():
    """DOP853 equilibrium and FE eigenvalues with its P(S), K(S), per current speed."""
    result = {}
    for speed in (0.5, 1.0, 2.0):
        ref = fe.EquilibriumReference(TABLE1, speed)
        p, c, z1, eps = ref.coefficients()
        in_plane = fe.in_plane_eta(0.0, z1, eps, COUNT, tension=p, coupling=c)
        out_of_plane = fe.out_of_plane_eta(z1, COUNT, tension=p)
        # mesh check: twice as many elements changes nothing at 1e-9
        finer = fe.in_plane_eta(0.0, z1, eps, COUNT, tension=p, coupling=c,
                                elements=2 * fe._mesh_for(COUNT, fe.DEFAULT_ORDER, None))
        assert np.max(np.abs(finer / in_plane - 1)) < 1e-9
        result[speed] = (ref, in_plane, out_of_plane)
    return result


@pytest.mark.parametrize("speed", (0.5, 1.0, 2.0))
def test_variable_tension_matches_fe(speed, references):
    ref, fe_in, fe_out = references[speed]
    eq = solve_equilibrium(TABLE1, speed)
    assert float(eq.tension_at_buoy) == pytest.approx(ref.tension_at_buoy, rel=1e-12)
    in_plane, out_of_plane = variable_tension_eigenvalues(TABLE1, eq, COUNT)
    in_error = np.abs(in_plane / fe_in - 1)
    out_error = np.abs(out_of_plane / fe_out - 1)
    print(f"\nV = {speed} m/s, variable tension vs FE: in plane max {in_error.max():.2e} "
          f"(mode {np.argmax(in_error) + 1}), out of plane max {out_error.max():.2e}")
    print("  in-plane eta  FE  ", np.array2string(fe_in, precision=8))
    print("               code ", np.array2string(in_plane, precision=8))
    assert out_error.max() < 1e-4
    assert in_error.max() < 1e-4, (
        f"in-plane mode {np.argmax(in_error) + 1}: code {in_plane[np.argmax(in_error)]!r}, "
        f"FE {fe_in[np.argmax(in_error)]!r} (relative {in_error.max():.2e})")


def test_in_plane_error_does_not_come_from_the_equilibrium_grid(references):
    """The same exact P, K, theta sampled on 32/64/128 intervals all match the FE.

    (With linear interpolation of K and a trapezoidal curvature integral the
    error was second order in the grid spacing, 2.3e-4 at 32 intervals; the
    profiles are now cubic Hermite with the exact slopes of eqs 15-16.)
    """
    ref, fe_in, _ = references[2.0]
    errors = []
    for intervals in (32, 64, 128):
        arc = np.linspace(0.0, TABLE1.cable.length, intervals + 1)
        eq = Equilibrium(speed=2.0, arc_length=arc, tension=ref.tension(arc),
                         angle=ref.angle(arc), curvature=ref.curvature(arc),
                         horizontal=0 * arc, vertical=0 * arc, buoy_drag=ref.buoy_drag)
        in_plane, _ = variable_tension_eigenvalues(TABLE1, eq, COUNT)
        errors.append(np.max(np.abs(in_plane / fe_in - 1)))
    print("\nV = 2 in-plane max error with exact data on 32/64/128 intervals:",
          ", ".join(f"{e:.2e}" for e in errors))
    assert max(errors) < 1e-6


# ----------------------------------------------------------- (c) basis convergence
def test_default_basis_is_converged():
    reference_size = 8 * default_basis_size(COUNT)
    sizes = (12, 16, 20, default_basis_size(COUNT), 40, 60, 120)
    print(f"\nRitz basis size vs max relative change of the lowest {COUNT} "
          f"(against basis {reference_size})")
    print("  V [m/s]  basis  in-plane   out-of-plane")
    for speed in (0.5, 1.0, 2.0):
        eq = solve_equilibrium(TABLE1, speed)
        best_in, best_out = variable_tension_eigenvalues(TABLE1, eq, COUNT,
                                                         basis_size=reference_size)
        changes = {}
        for size in sizes:
            in_plane, out_of_plane = variable_tension_eigenvalues(TABLE1, eq, COUNT,
                                                                  basis_size=size)
            changes[size] = (np.max(np.abs(in_plane / best_in - 1)),
                             np.max(np.abs(out_of_plane / best_out - 1)))
            marker = "  <- default" if size == default_basis_size(COUNT) else ""
            print(f"  {speed:6.1f}  {size:5d}  {changes[size][0]:.2e}   "
                  f"{changes[size][1]:.2e}{marker}")
        assert max(changes[default_basis_size(COUNT)]) < 1e-6
        assert changes[12][1] > changes[default_basis_size(COUNT)][1]   # the table can fail


# ----------------------------------------------------------- (d) taut vs variable
@pytest.mark.parametrize("speed", (0.5, 1.0, 2.0))
def test_taut_versus_variable_tension(speed, references):
    ref, fe_in, fe_out = references[speed]
    eq = solve_equilibrium(TABLE1, speed)
    modal = modal_parameters(TABLE1, eq)
    taut_in = in_plane_eigenvalues(modal.lambda_squared, modal.mass_ratio, modal.strain,
                                   count=COUNT)
    taut_out = out_of_plane_eigenvalues(modal.mass_ratio, count=COUNT)
    var_in, var_out = variable_tension_eigenvalues(TABLE1, eq, COUNT)
    xi = np.linspace(0.0, 1.0, 4001)
    p = ref.tension(xi * ref.length) / ref.tension_at_buoy
    mean_p = np.trapezoid(p, xi)
    mean_k = np.trapezoid(ref.curvature(xi * ref.length), xi)
    ratio_in, ratio_out = var_in / taut_in, var_out / taut_out
    print(f"\nV = {speed} m/s: sqrt(mean P / P^L) = {math.sqrt(mean_p):.4f}, "
          f"mean K / K^L = {mean_k / ref.curvature(ref.length):.3f}, "
          f"lambda/pi = {modal.lambda_over_pi:.2f}")
    print("  variable/taut in plane    ", np.array2string(ratio_in, precision=4))
    print("  variable/taut out of plane", np.array2string(ratio_out, precision=4))

    # Out of plane, rigorously: p_min <= P/P^L <= 1 bounds the Rayleigh quotient, so
    # sqrt(p_min) <= eta_var/eta_taut <= 1; and the mean tension sets the ratio to < 0.5 %.
    assert np.all(ratio_out < 1) and np.all(ratio_out > math.sqrt(p.min()))
    assert np.max(np.abs(ratio_out / math.sqrt(mean_p) - 1)) < 5e-3
    # In plane: the lower mean tension lowers every frequency by about sqrt(mean P/P^L) too,
    # but the stretching-sensitive modes also see the mean curvature instead of K^L.  The taut
    # model with the cable-averaged P and K predicts the variable-tension roots (to 3 % even
    # where the taut model itself is 14 % off).
    mean_tension = mean_p * ref.tension_at_buoy
    averaged = in_plane_eigenvalues((mean_k * ref.length)**2 * ref.stiffness / mean_tension,
                                    ref.mass_ratio, mean_tension / ref.stiffness,
                                    count=COUNT) * math.sqrt(mean_p)
    prediction_error = np.abs(fe_in / averaged - 1)
    taut_error = np.abs(fe_in / taut_in - 1)
    assert prediction_error.max() < 0.03
    assert prediction_error.max() < taut_error.max()
    # the odd (quasi-antisymmetric) modes from the third on barely stretch: sqrt(mean P/P^L)
    odd = ratio_in[2::2]
    assert np.max(np.abs(odd / math.sqrt(mean_p) - 1)) < 0.015
    assert np.all(ratio_in[2:] < 1)
    # sign of the second mode's extra shift: softer where the mean curvature is larger
    # (Fig. 9: the second frequency falls as the curvature grows), for lambda/pi > 2
    if modal.lambda_over_pi > 2:
        second = ratio_in[1] / math.sqrt(mean_p) - 1
        assert np.sign(second) == -np.sign(mean_k / ref.curvature(ref.length) - 1)
        assert abs(second) > 0.02
