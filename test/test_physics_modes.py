"""Taut-model roots (modes.py) against the independent finite elements of fe_reference.py.

Every comparison is one to one: the lowest N roots of the code and the lowest
N FE eigenvalues, sorted, element by element, so a missed or spurious root
shifts the lists and fails.  The FE itself is checked against exact limits
and by mesh refinement first.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import fe_reference as fe
from cable_buoy_ros.physics import modes
from conftest import worst_differences

TABLE1_EPS = 3.7e-4           # P^L / EA of Table 1 (1140 N / 3.1e6 N)
LARGE_EPS = 1.0e-2
LAMBDA_OVER_PI = (0.0, 0.5, 2.0, 6.0, 10.0, 20.0)
MASS_RATIOS = (0.01, 0.1, 1.0, 10.0, 100.0, 1000.0)
COUNT = 20
TOLERANCE = 1e-7              # order-6 FE at eta h <= 2.2 is good to ~1e-9
_record, _report = worst_differences("max relative difference, code vs FE:", 40)


def _compare(code, reference, name, tolerance=TOLERANCE):
    code, reference = np.asarray(code), np.asarray(reference)
    assert code.shape == reference.shape
    assert np.all(np.diff(code) > 0), "roots not strictly increasing"
    difference = np.abs(code / reference - 1.0)
    _record(name, difference.max())
    worst = int(np.argmax(difference))
    assert difference.max() < tolerance, (
        f"mode {worst + 1}: code {code[worst]!r} vs FE {reference[worst]!r}\n"
        f"code {code}\nFE   {reference}")


# ----------------------------------------------------------- the FE itself
def test_fe_converges_to_exact_string_limits():
    """z1 = 0: (n - 1/2) pi in plane and out of plane; z1 = inf, lambda = 0: n pi."""
    n = np.arange(1, 31)
    np.testing.assert_allclose(fe.out_of_plane_eta(0.0, 30), (n - 0.5) * math.pi, rtol=1e-9)
    np.testing.assert_allclose(fe.in_plane_eta(25.0, 0.0, TABLE1_EPS, 30), (n - 0.5) * math.pi,
                               rtol=1e-9)
    np.testing.assert_allclose(fe.out_of_plane_eta(math.inf, 30), n * math.pi, rtol=1e-9)
    np.testing.assert_allclose(fe.in_plane_eta(0.0, math.inf, TABLE1_EPS, 30), n * math.pi,
                               rtol=1e-9)


def test_fe_mesh_convergence_and_quadratic_richardson():
    """Default mesh vs a mesh twice as fine, and quadratic elements + Richardson agree."""
    case = ((6 * math.pi)**2, 10.0, TABLE1_EPS)
    default = fe.in_plane_eta(*case, COUNT)
    fine = fe.in_plane_eta(*case, COUNT, elements=2 * fe._mesh_for(COUNT, 6, None))
    assert np.max(np.abs(default / fine - 1)) < 1e-9
    # quadratic elements converge as h^4 in eigenvalue: 200 and 400 elements, extrapolated
    coarse = fe.in_plane_eta(*case, 10, elements=200, order=2)**2
    finer = fe.in_plane_eta(*case, 10, elements=400, order=2)**2
    extrapolated = np.sqrt(fe.richardson(coarse, finer, 2.0, 4))
    assert np.max(np.abs(np.sqrt(finer) / fine[:10] - 1)) > 1e-8      # quadratic alone is worse
    assert np.max(np.abs(extrapolated / fine[:10] - 1)) < 1e-8


# ----------------------------------------------------------- the grid
@pytest.fixture(scope="module")
def out_of_plane_reference():
    return {z1: fe.out_of_plane_eta(z1, COUNT) for z1 in MASS_RATIOS}


@pytest.mark.parametrize("z1", MASS_RATIOS)
def test_out_of_plane_roots_match_fe(z1, out_of_plane_reference):
    _compare(modes.out_of_plane_eigenvalues(z1, count=COUNT), out_of_plane_reference[z1],
             "out of plane, grid")


@pytest.mark.parametrize("eps", (TABLE1_EPS, LARGE_EPS))
@pytest.mark.parametrize("z1", MASS_RATIOS)
@pytest.mark.parametrize("lam_over_pi", LAMBDA_OVER_PI)
def test_in_plane_roots_match_fe_on_grid(lam_over_pi, z1, eps):
    lam2 = (lam_over_pi * math.pi)**2
    code = modes.in_plane_eigenvalues(lam2, z1, eps, count=COUNT)
    _compare(code, fe.in_plane_eta(lam2, z1, eps, COUNT), f"in plane, grid eps={eps:g}")


def test_grid_axial_resonances_are_roots_where_the_families_decouple(out_of_plane_reference):
    """Where the grid of the test above puts the buoy's axial resonance eta_axial =
    1/sqrt(eps z1) among the first 20 modes (at least six of its (z1, eps): the grid is
    meant to cross it), at lambda = 0 eq (30) factorises into eta_axial and the
    out-of-plane roots of eq (32): the in-plane spectrum is exactly their union."""
    inside = [(z1, eps) for z1 in MASS_RATIOS for eps in (TABLE1_EPS, LARGE_EPS)
              if 1.0 / math.sqrt(eps * z1) < COUNT * math.pi]
    assert len(inside) >= 6
    for z1, eps in inside:
        expected = np.sort(np.append(out_of_plane_reference[z1], 1.0 / math.sqrt(eps * z1)))
        _compare(modes.in_plane_eigenvalues(0.0, z1, eps, count=COUNT), expected[:COUNT],
                 f"in plane at lambda = 0, grid eps={eps:g}")


@pytest.mark.parametrize("z1", (100.0, 1000.0))
@pytest.mark.parametrize("lam_over_pi", np.round(np.concatenate([
    np.linspace(1.9, 2.1, 9), np.linspace(3.95, 4.05, 5), np.linspace(5.98, 6.02, 3)]), 4))
def test_in_plane_roots_match_fe_in_veering_regions(lam_over_pi, z1):
    """Fig. 4(e): near lambda/pi = 2n the symmetric and antisymmetric branches veer."""
    lam2 = (lam_over_pi * math.pi)**2
    code = modes.in_plane_eigenvalues(lam2, z1, TABLE1_EPS, count=12)
    _compare(code, fe.in_plane_eta(lam2, z1, TABLE1_EPS, 12), "in plane, veering")


@pytest.fixture(scope="module")
def veering_points():
    """Closest approach of in-plane branches 3 and 4 (FE), lambda/pi in (0.5, 2.5)."""
    from scipy.optimize import minimize_scalar

    points = {}
    for z1 in (100.0, 1000.0, 1e4):
        def gap(lam_over_pi):
            reference = fe.in_plane_eta((lam_over_pi * math.pi)**2, z1, TABLE1_EPS, 5)
            return (reference[3] - reference[2]) / reference[3]
        grid = np.linspace(0.5, 2.5, 81)
        start = grid[int(np.argmin([gap(x) for x in grid]))]
        best = minimize_scalar(gap, bounds=(start - 0.025, start + 0.025), method="bounded",
                               options={"xatol": 1e-7})
        points[z1] = (best.x, best.fun)
    print("\nveering of branches 3/4 (FE): z1 -> (lambda/pi, relative gap):", points)
    return points


def test_veering_migrates_to_lambda_2pi_and_never_closes(veering_points):
    """Fig. 4: veering (no crossing) whose location moves to lambda/pi = 2 as z1 -> inf."""
    locations = [veering_points[z1][0] for z1 in (100.0, 1000.0, 1e4)]
    gaps = [veering_points[z1][1] for z1 in (100.0, 1000.0, 1e4)]
    assert locations[0] < locations[1] < locations[2] < 2.0
    assert 2.0 - locations[2] < 0.02
    # the gap is set by the tiny stretching of the near-2 pi string mode (its int X ~ 1/(z1 eta)^2)
    assert gaps[0] > gaps[1] > gaps[2] > 0
    assert gaps[0] < 1e-5


@pytest.mark.parametrize("z1", (100.0, 1000.0, 1e4))
def test_code_resolves_the_veering_gap(z1, veering_points):
    lam_over_pi, gap = veering_points[z1]
    lam2 = (lam_over_pi * math.pi)**2
    code = modes.in_plane_eigenvalues(lam2, z1, TABLE1_EPS, count=12)
    _compare(code, fe.in_plane_eta(lam2, z1, TABLE1_EPS, 12), "in plane, veering")
    code_gap = (code[3] - code[2]) / code[3]
    assert code_gap > 0
    assert abs(code_gap - gap) < max(1e-3 * gap, 5e-10)       # within the FE's own accuracy
    # the two veering roots straddle the out-of-plane root between them (interlacing)
    between = fe.out_of_plane_eta(z1, 4)[2]
    assert code[2] <= between <= code[3]


def _axial_cases():
    cases = []
    for z1, eps in ((1.0, 1e-3), (0.3, 1e-2), (10.0, 1e-3), (0.1, 2e-2)):
        cases.append((z1, eps))                      # eta_axial = 1/sqrt(eps z1) inside
    # eta_axial exactly on an out-of-plane root, i.e. on a bracket end
    for z1, index in ((0.1, 4), (1.0, 7), (10.0, 2)):
        root = fe.out_of_plane_eta(z1, index + 1)[index]
        cases.append((z1, 1.0 / (z1 * root**2)))
    return cases


@pytest.mark.parametrize("lam_over_pi", (0.0, 1e-6, 0.5, 2.0, 6.0))
@pytest.mark.parametrize("z1,eps", _axial_cases())
def test_in_plane_roots_match_fe_across_axial_resonance(z1, eps, lam_over_pi):
    axial = 1.0 / math.sqrt(eps * z1)
    assert axial < 18 * math.pi
    lam2 = (lam_over_pi * math.pi)**2
    code = modes.in_plane_eigenvalues(lam2, z1, eps, count=COUNT)
    reference = fe.in_plane_eta(lam2, z1, eps, COUNT)
    if lam_over_pi == 0.0:
        # decoupled: the out-of-plane roots plus the axial one (a double root if they meet)
        expected = np.sort(np.append(fe.out_of_plane_eta(z1, COUNT), axial))[:COUNT]
        np.testing.assert_allclose(reference, expected, rtol=1e-8)
        code_diff = np.abs(code / expected - 1)
        assert code_diff.max() < TOLERANCE
        return
    _compare(code, reference, "in plane, axial resonance")


# ----------------------------------------------------------- 100 roots
@pytest.mark.parametrize("lam_over_pi,z1,eps", [(6.0, 3.44, TABLE1_EPS), (20.0, 100.0, 1e-3),
                                                (2.0, 0.05, 0.02)])
def test_hundred_roots(lam_over_pi, z1, eps):
    lam2 = (lam_over_pi * math.pi)**2
    roots = modes.in_plane_eigenvalues(lam2, z1, eps, count=100)
    assert roots.shape == (100,)
    assert np.all(np.diff(roots) > 0)
    # residual of F = eta (beta - z1 eta^2) D3 + z1 lambda^2 Q, relative to its terms' scale
    beta = 1.0 / eps
    d3 = np.cos(roots) - z1 * roots * np.sin(roots)
    q = roots * np.cos(roots) - np.sin(roots) - z1 * roots**2 * np.sin(roots) \
        + 2 * z1 * roots * (1 - np.cos(roots))
    scale = roots * np.abs(beta - z1 * roots**2) * (1 + z1 * roots) \
        + z1 * lam2 * (1 + roots + 3 * z1 * roots**2)
    residual = np.abs(roots * (beta - z1 * roots**2) * d3 + z1 * lam2 * q) / scale
    assert residual.max() < 1e-12
    # exactly one root per interlacing bracket (eta3_{n-1}, eta3_n), eta3_0 = 0 (brackets:
    # eq (32) roots, checked against the FE and by their residual elsewhere).  F is scanned on
    # 2000 interior points per bracket: at most one sign change, and the code's root in its
    # cell.  With no sign change the root must sit on a bracket end: a string mode whose
    # stretching weight w = (int X3)^2 / int X3^2 is so small (X3 ~ sin(eta3 xi), eta3 ~ 2 m pi)
    # that the in-plane root is the out-of-plane one to rounding.
    brackets = np.concatenate([[0.0], modes.out_of_plane_eigenvalues(z1, count=100)])
    np.testing.assert_allclose(brackets[1:31], fe.out_of_plane_eta(z1, 30), rtol=1e-8)
    assert np.all(roots >= brackets[:-1]) and np.all(roots <= brackets[1:])
    on_end = 0
    for n in range(100):
        grid = np.linspace(brackets[n], brackets[n + 1], 2002)
        grid[0] = max(grid[0], 1e-9)           # F(0) = 0 is the trivial root eta = 0
        f = modes.in_plane_characteristic(grid, lam2, z1, eps)
        resolved = np.abs(f) > 1e-10 * np.max(np.abs(f))   # an end that is a root to rounding
        grid, f = grid[resolved], f[resolved]              # has no sign
        changes = np.flatnonzero(np.sign(f[1:]) != np.sign(f[:-1]))
        interior = changes[(changes > 0) & (changes < len(grid) - 2)]
        assert len(interior) <= 1, f"bracket {n + 1}: {len(interior)} sign changes"
        if len(changes) == 1:
            i = changes[0]
            assert grid[i] <= roots[n] <= grid[i + 1], f"bracket {n + 1}"
            continue
        end = brackets[n] if roots[n] - brackets[n] < brackets[n + 1] - roots[n] \
            else brackets[n + 1]
        assert abs(roots[n] / end - 1) < 1e-9, f"bracket {n + 1}"
        weight = (1 - math.cos(end))**2 / end**2 / (0.5 - math.sin(2 * end) / (4 * end))
        assert weight < 1e-4, f"bracket {n + 1}: root on an end with weight {weight:.2e}"
        on_end += 1
    assert on_end < 60
    # the first 30 against the FE
    _compare(roots[:30], fe.in_plane_eta(lam2, z1, eps, 30), "in plane, first 30 of 100")


@pytest.mark.parametrize("lam_over_pi,z1,eps", [(6.0, 3.44, TABLE1_EPS), (2.0, 1000.0, 1e-2),
                                                (0.0, 0.0, TABLE1_EPS), (10.0, 0.1, 1e-2)])
def test_eta_max_returns_every_root_below_it(lam_over_pi, z1, eps):
    lam2 = (lam_over_pi * math.pi)**2
    for eta_max in (0.3, math.pi, 50.0, 10 * math.pi + 1e-9):
        reference = fe.in_plane_eta(lam2, z1, eps, 40)
        code = modes.in_plane_eigenvalues(lam2, z1, eps, eta_max=eta_max)
        expected = reference[reference <= eta_max * (1 - 1e-9)]
        assert len(code) in (len(expected), len(reference[reference <= eta_max * (1 + 1e-9)]))
        np.testing.assert_allclose(code[:len(expected)], expected, rtol=1e-7)
        out = fe.out_of_plane_eta(z1, 40)
        code_out = modes.out_of_plane_eigenvalues(z1, eta_max=eta_max)
        assert len(code_out) in (np.count_nonzero(out <= eta_max * (1 - 1e-9)),
                                 np.count_nonzero(out <= eta_max * (1 + 1e-9)))


# ----------------------------------------------------------- limits
def test_massless_buoy_limit():
    n = np.arange(1, 41)
    for lam_over_pi in LAMBDA_OVER_PI:
        np.testing.assert_allclose(
            modes.in_plane_eigenvalues((lam_over_pi * math.pi)**2, 0.0, TABLE1_EPS, count=40),
            (n - 0.5) * math.pi, rtol=1e-12)
    np.testing.assert_allclose(modes.out_of_plane_eigenvalues(0.0, count=40), (n - 0.5) * math.pi,
                               rtol=1e-12)
    # and continuously: z1 = 1e-8 is within 1e-6 of it
    np.testing.assert_allclose(modes.in_plane_eigenvalues(100.0, 1e-8, TABLE1_EPS, count=10),
                               (n[:10] - 0.5) * math.pi, rtol=1e-6)


@pytest.mark.parametrize("lam_over_pi", (0.0, 0.5, 2.0, 6.0, 10.0, 20.0))
def test_infinite_buoy_limit_is_fixed_fixed_fe(lam_over_pi):
    lam2 = (lam_over_pi * math.pi)**2
    code = modes.in_plane_eigenvalues(lam2, math.inf, TABLE1_EPS, count=16)
    reference = fe.in_plane_eta(lam2, math.inf, TABLE1_EPS, 16)
    if lam_over_pi in (2.0, 6.0, 10.0, 20.0):
        # lambda/pi = 2n is a crossing (eq 35 root = 2 n pi): compare with a tolerance on the
        # double root rather than strict monotonicity
        np.testing.assert_allclose(code, reference, rtol=1e-7)
    else:
        _compare(code, reference, "in plane, z1 = inf")
    np.testing.assert_allclose(modes.out_of_plane_eigenvalues(math.inf, count=16),
                               np.arange(1, 17) * math.pi, rtol=1e-14)


@pytest.mark.parametrize("lam_over_pi", (0.5, 3.0, 6.0, 10.0))
def test_large_buoy_mass_approaches_fixed_fixed_with_two_roots_to_zero(lam_over_pi):
    """Fig. 4 text: as z1 grows the first two in-plane frequencies go to zero (pendulum and
    the buoy's axial mode) and the rest tend to the fixed-support spectrum."""
    lam2 = (lam_over_pi * math.pi)**2
    fixed = modes.in_plane_eigenvalues(lam2, math.inf, TABLE1_EPS, count=12)
    fixed_fe = fe.in_plane_eta(lam2, math.inf, TABLE1_EPS, 12)
    np.testing.assert_allclose(fixed, fixed_fe, rtol=1e-7)
    deviation = {}
    for z1 in (1e4, 1e6, 1e8):
        roots = modes.in_plane_eigenvalues(lam2, z1, TABLE1_EPS, count=14)
        assert roots[0] < 2.0 / math.sqrt(z1) and roots[1] < 2.0 / math.sqrt(TABLE1_EPS * z1)
        deviation[z1] = np.max(np.abs(roots[2:] / fixed_fe - 1))
        # interlacing with the out-of-plane pendulum root eta3_1^2 ~ 1/(z1 + 1/3)
        pendulum = fe.out_of_plane_eta(z1, 2)[0]
        assert abs(pendulum * math.sqrt(z1 + 1.0 / 3.0) - 1) < 1e-3
        assert 0 < roots[0] <= pendulum * (1 + 1e-9) and pendulum <= roots[1] * (1 + 1e-9)
    assert deviation[1e6] < 1e-2
    assert deviation[1e8] < 2e-4
    # convergence like 1/(eps z1): two decades of z1 reduce the deviation ~100 times
    assert deviation[1e8] < deviation[1e6] / 30


# ----------------------------------------------------------- mode shapes
@pytest.mark.parametrize("lam_over_pi,z1", [(10.0, 0.1), (10.0, 1.0), (2.0, 30.0), (0.8, 1.0),
                                            (6.0, 100.0), (0.0, 1.0)])
def test_in_plane_mode_shapes_match_fe_eigenvectors(lam_over_pi, z1):
    lam2 = (lam_over_pi * math.pi)**2
    etas, xi, vectors = fe.in_plane_modes(lam2, z1, TABLE1_EPS, 10)
    roots = modes.in_plane_eigenvalues(lam2, z1, TABLE1_EPS, count=10)
    np.testing.assert_allclose(roots, etas, rtol=1e-7)
    gaps = np.diff(etas) / etas[1:]
    for n in range(10):
        isolated = (n == 0 or gaps[n - 1] > 1e-3) and (n == 9 or gaps[n] > 1e-3)
        if not isolated:
            continue
        fe_shape = vectors[:, n] / vectors[np.argmax(np.abs(vectors[:, n])), n]
        code = modes.in_plane_mode_shape(roots[n], lam2, z1, TABLE1_EPS, xi)
        code = code / code[np.argmax(np.abs(fe_shape))]
        np.testing.assert_allclose(code, fe_shape, atol=1e-5, err_msg=f"mode {n + 1}")


# ----------------------------------------------------------- mode numbers
@pytest.mark.parametrize("z1", (0.0, 1e-8, 0.05, 3.44, 100.0, 1e4, math.inf))
def test_mode_numbers_give_the_count_list_roots_bit_for_bit(z1):
    """modes= solves only the brackets asked for; each root is the count= list's, exactly."""
    rng = np.random.default_rng(11)
    lam2 = (np.array([0.0, 2.0, 6.0, 20.0]) * math.pi)**2
    eps = np.array([TABLE1_EPS, 1e-3, LARGE_EPS, TABLE1_EPS])
    numbers = rng.integers(1, 121, size=(4, 9))
    numbers[0, :3] = (1, 1, 120)                           # repeats and the ends of the list
    full = modes.in_plane_eigenvalues(lam2, z1, eps, count=120)
    np.testing.assert_array_equal(modes.in_plane_eigenvalues(lam2, z1, eps, modes=numbers),
                                  np.take_along_axis(full, numbers - 1, axis=1))
    # one list of modes for every parameter set, and the out-of-plane roots likewise
    np.testing.assert_array_equal(modes.in_plane_eigenvalues(lam2, z1, eps, modes=numbers[1]),
                                  full[:, numbers[1] - 1])
    out_of_plane = modes.out_of_plane_eigenvalues(z1, count=120)
    np.testing.assert_array_equal(modes.out_of_plane_eigenvalues(z1, modes=numbers),
                                  out_of_plane[numbers - 1])
    if math.isfinite(z1):
        solver = modes.InPlaneRoots(z1, out_of_plane)
        np.testing.assert_array_equal(solver(lam2, eps, numbers),
                                      np.take_along_axis(full, numbers - 1, axis=1))


def test_mode_numbers_with_a_mass_ratio_per_row():
    z1 = np.array([0.1, 3.44, 50.0])
    numbers = np.array([[1, 7, 40], [2, 3, 33], [5, 5, 60]])
    full = modes.out_of_plane_eigenvalues(z1, count=60)
    np.testing.assert_array_equal(modes.out_of_plane_eigenvalues(z1, modes=numbers),
                                  np.take_along_axis(full, numbers - 1, axis=1))
    full = modes.in_plane_eigenvalues(250.0, z1, TABLE1_EPS, count=60)
    np.testing.assert_array_equal(modes.in_plane_eigenvalues(250.0, z1, TABLE1_EPS,
                                                             modes=numbers),
                                  np.take_along_axis(full, numbers - 1, axis=1))


def test_brackets_bound_the_roots_with_their_limits():
    """Out-of-plane root n in ((n-1) pi, (n-1/2) pi) for 0 < z1 < inf: the upper end at
    z1 = 0 (eq 34), the lower end as z1 -> inf, where the pendulum root goes to 0 and the
    fixed-fixed string (z1 = inf) is numbered from n pi; in-plane root n in its interlacing
    bracket (in_plane_brackets), for z1 = inf between string roots n and n+1."""
    n = np.arange(1, 201)
    for z1 in (1e-6, 0.1, 3.44, 100.0, 1e6):
        roots = modes.out_of_plane_eigenvalues(z1, count=200)
        assert np.all(roots > (n - 1) * math.pi) and np.all(roots < (n - 0.5) * math.pi)
    np.testing.assert_array_equal(modes.out_of_plane_eigenvalues(0.0, count=200),
                                  (n - 0.5) * math.pi)
    heavy = modes.out_of_plane_eigenvalues(1e10, count=200)
    assert heavy[0] < 1e-4
    np.testing.assert_allclose(heavy[1:], (n[1:] - 1) * math.pi, rtol=1e-9)
    np.testing.assert_allclose(modes.out_of_plane_eigenvalues(math.inf, count=200), n * math.pi,
                               rtol=1e-15)
    for z1 in (0.0, 0.1, 3.44, 100.0, math.inf):
        lower, upper = modes.in_plane_brackets(modes.out_of_plane_eigenvalues(z1, count=151), z1)
        for lam_over_pi in (0.0, 2.0, 6.0, 20.0):
            roots = modes.in_plane_eigenvalues((lam_over_pi * math.pi)**2, z1, TABLE1_EPS,
                                               count=150)
            assert np.all(roots >= lower[:150] * (1 - 1e-15)), (z1, lam_over_pi)
            assert np.all(roots <= upper[:150] * (1 + 1e-15)), (z1, lam_over_pi)


def test_mode_number_errors():
    with pytest.raises(ValueError, match="exactly one"):
        modes.in_plane_eigenvalues(1.0, 1.0, TABLE1_EPS, count=3, modes=[1, 2])
    with pytest.raises(ValueError, match="start at 1"):
        modes.out_of_plane_eigenvalues(1.0, modes=[0, 1])
    with pytest.raises(ValueError, match="integer"):
        modes.out_of_plane_eigenvalues(1.0, modes=[1.0, 2.0])
    with pytest.raises(ValueError, match="needs as many"):
        modes.in_plane_eigenvalues(1.0, 1.0, TABLE1_EPS, modes=[3, 9],
                                   out_of_plane=modes.out_of_plane_eigenvalues(1.0, count=5))
    with pytest.raises(ValueError, match="finite"):
        modes.InPlaneRoots(math.inf, np.arange(1, 5) * math.pi)
