"""Symbolic derivation of the linearised equations (22)-(28) and of eqs (30)-(35).

The OCR text of the paper prints both wave speeds as ``v_t`` (or ``v_i``):
here the linearisation of the dimensional equations (1)-(7) decides which is
which (``v_t^2 = P/(m_e D)`` on ``u_2,ss``, ``v_l^2 = EA/(m_e D)`` on
``k G``), the harmonic ansatz (29) is solved with sympy, and the 3x3
determinant of the boundary/stretching conditions is shown to be a constant
multiple of ``modes.in_plane_characteristic``.  Everything is compared with
the code only after it has been derived here.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
import sympy as sp

from cable_buoy_ros.physics import modes

# ------------------------------------------------------------------ symbols
S, s, t = sp.symbols("S s t", real=True)
eta, lam, z1, eps = sp.symbols("eta lambda z_1 epsilon", positive=True)
P, EA, K, L, D, m_e, m_v, M_b, delta, kappa = sp.symbols(
    "P EA K L D m_e mprime Mprime delta kappa", positive=True)
vt2, vl2 = sp.symbols("v_t2 v_l2", positive=True)


def _characteristic_from_code_doc():
    """F = eta (1/eps - z1 eta^2) D3 + z1 lambda^2 Q: the factorisation documented in modes.py.

    Used only as a symbolic *target*; its equality with the derivation is the test.
    """
    d3 = sp.cos(eta) - z1 * eta * sp.sin(eta)
    q = eta * sp.cos(eta) - sp.sin(eta) - z1 * eta**2 * sp.sin(eta) \
        + 2 * z1 * eta * (1 - sp.cos(eta))
    return eta * (1 / eps - z1 * eta**2) * d3 + z1 * lam**2 * q


def _eq30_ocr(ratio_1, ratio_2):
    """Eq (30) as printed, with its two garbled velocity ratios given explicitly."""
    return ((-lam**2 - (z1 * lam**2 + ratio_1) * eta**2 + z1 * eta**4) * sp.sin(eta)
            + 2 * z1 * lam**2 * eta
            + (-eta**3 + (ratio_2 / z1 + lam**2 - 2 * z1 * lam**2) * eta) * sp.cos(eta))


# ------------------------------------------------- (1)-(7) -> (22)-(28)
@pytest.fixture(scope="module")
def linearised():
    """Linear parts of eqs (1), (2), (5), (6) with constant P and K.

    ``h`` is the exact stretch of the centreline in the Frenet frame,
    ``|(1 + U1' - K U2) t + (U2' + K U1) n| - 1``, Psi = psi (1 + U1' - K U2),
    psi = P + EA h.  The static parts (P' = 0, K P balancing weight and drag)
    cancel; U1,tt is dropped in (1) (quasi-static stretching).
    """
    a = sp.Function("a")(S)     # U_1 / delta
    b = sp.Function("b")(S)     # U_2 / delta
    u1, u2 = delta * a, delta * b
    stretch = sp.sqrt((1 + u1.diff(S) - K * u2)**2 + (u2.diff(S) + K * u1)**2) - 1
    psi = P + EA * stretch
    big_psi = psi * (1 + u1.diff(S) - K * u2)

    def linear(expr):
        return sp.expand(sp.diff(expr, delta).subs(delta, 0).doit())

    return {
        "a": a, "b": b,
        "h": linear(stretch),
        # eq (1) without inertia and loads: [Psi]_S - K psi (U2' + K U1)
        "tangential": linear(big_psi.diff(S) - K * psi * (u2.diff(S) + K * u1)),
        # eq (2) internal force minus the static K P: [psi (U2' + K U1)]_S + K Psi - K P
        "normal": linear((psi * (u2.diff(S) + K * u1)).diff(S) + K * big_psi - K * P),
        # eq (5): M' U1,tt = ... - Psi^L  (dynamic part: -(Psi - P))
        "buoy_tangential": linear(-(big_psi - P)),
        # eq (6): M' U2,tt = ... - psi^L (U2' + K U1)
        "buoy_normal": linear(-psi * (u2.diff(S) + K * u1)),
    }


def _taut_scaling(expr, a, b):
    """Small-sag, taut ordering: EA = P/eps, K L = kappa sqrt(eps), U1 = sqrt(eps) L A1.

    lambda^2 = (K L)^2 EA / P = kappa^2 stays O(1) while eps = P/EA -> 0, and the
    tangential displacement is O(K L) times the normal one.
    """
    a1 = sp.Function("A1")(S)
    return sp.expand(expr.subs(a, sp.sqrt(eps) * L * a1).doit()
                     .subs({EA: P / eps, K: kappa * sp.sqrt(eps) / L})), a1


def test_strain_is_the_linearised_stretch(linearised):
    a, b = linearised["a"], linearised["b"]
    assert sp.simplify(linearised["h"] - (a.diff(S) - K * b)) == 0


def test_tension_speed_multiplies_u2ss_and_axial_speed_multiplies_kG(linearised):
    """Leading order of eq (2) is P U2,SS + EA K h: v_t^2 on u_2,ss, v_l^2 on k G."""
    a, b, h = linearised["a"], linearised["b"], linearised["h"]
    normal, a1 = _taut_scaling(linearised["normal"], a, b)
    correct, _ = _taut_scaling(P * b.diff(S, 2) + EA * K * h, a, b)
    swapped, _ = _taut_scaling(EA * b.diff(S, 2) + P * K * h, a, b)
    # the difference from the correct reading vanishes as eps -> 0 ...
    assert sp.limit(normal - correct, eps, 0) == 0
    assert normal.subs(eps, 0) != 0      # ... and the leading term itself is not trivial
    # ... while the OCR's other reading is wrong at leading order (it even diverges)
    assert sp.limit(sp.expand(eps * (normal - swapped)), eps, 0) != 0

    # Non-dimensional form (22): S = D s, U2 = D u2, K = k/D, h = G.
    u2, G, k = sp.Function("u2")(s, t), sp.Symbol("G"), sp.Symbol("k")
    dimensional = m_v * D * u2.diff(t, 2) - (P / D) * u2.diff(s, 2) - EA * (k / D) * G
    eq22 = (m_v / m_e) * D * u2.diff(t, 2) - vt2 * u2.diff(s, 2) - vl2 * k * G
    assert sp.simplify(dimensional / m_e
                       - eq22.subs({vt2: P / (m_e * D), vl2: EA / (m_e * D)})) == 0


def test_quasi_static_stretching_gives_uniform_dynamic_strain(linearised):
    """Leading order of eq (1) without U1,tt is (EA h)_S = 0: h is uniform, eq (27)."""
    a, b, h = linearised["a"], linearised["b"], linearised["h"]
    tangential, _ = _taut_scaling(linearised["tangential"], a, b)
    strain_slope, _ = _taut_scaling(EA * h.diff(S), a, b)
    order = sp.sqrt(eps)                               # both are O(eps^-1/2)
    assert sp.limit(sp.expand(order * (tangential - strain_slope)), eps, 0) == 0
    assert sp.expand(order * strain_slope).subs(eps, 0) != 0
    # h uniform and U1(0) = 0:  h = (1/L) int_0^L (U1' - K U2) dS = (U1^L - int K U2)/L


def test_buoy_equations_and_axial_frequency(linearised):
    """Eq (5) -> M' U1,tt = -EA h, i.e. (28) with omega_1^2 = EA/(L M'); eq (6) -> (25)."""
    a, b, h = linearised["a"], linearised["b"], linearised["h"]
    tangential, _ = _taut_scaling(linearised["buoy_tangential"], a, b)
    target, _ = _taut_scaling(-EA * h, a, b)
    order = sp.sqrt(eps)
    assert sp.limit(sp.expand(order * (tangential - target)), eps, 0) == 0
    normal, _ = _taut_scaling(linearised["buoy_normal"], a, b)
    assert sp.limit(normal - (-P * b.diff(S)), eps, 0) == 0

    # With h = (U1^L - I)/L:  M' U1,tt + (EA/L) U1 = (EA/L) I, so omega_1^2 = EA/(L M').
    u1_l, integral, omega = sp.symbols("U1L I omega")
    residual = -M_b * omega**2 * u1_l + EA * (u1_l - integral) / L
    omega1_squared = sp.solve(residual.subs(integral, 0), omega**2)[0]
    assert sp.simplify(omega1_squared - EA / (L * M_b)) == 0
    # non-dimensional (28): u1 = U1/D, I = D int k u2 ds, G = (D/L)(u1 - int k u2 ds)
    u1_nd, int_nd = sp.symbols("u1 J")
    lhs = sp.expand((-EA * (D * u1_nd - D * int_nd) / L) / (M_b * D))
    assert sp.simplify(lhs + omega1_squared * (u1_nd - int_nd)) == 0


# ------------------------------------------------- (29) -> (30)
@pytest.fixture(scope="module")
def determinant():
    """Solve (22) with the ansatz (29) and form the determinant of (25), (27), (28).

    Unknowns: the sine amplitude A, the strain G and the buoy's u1^L, so the
    determinant is entire in eta (no division by omega_1^2 - omega^2).
    """
    ell = L / D
    phi = eta / ell                                       # eta = L phi / D
    k = lam * sp.sqrt(eps) / ell                          # lambda^2 = v_l^2 k^2 ell^2 / v_t^2
    omega2 = phi**2 * m_e * vt2 / (m_v * D)               # phi^2 = m' D omega^2/(m_e v_t^2)
    G, amplitude, u1 = sp.symbols("G A u1")
    X = sp.Function("X")
    ode = sp.Eq(-(m_v / m_e) * D * omega2 * X(s), vt2 * X(s).diff(s, 2) + vl2 * k * G)
    solution = sp.dsolve(ode, X(s), ics={X(0): 0}).rhs
    constant = [c for c in solution.free_symbols if c.name.startswith("C")]
    assert len(constant) == 1
    shape = solution.subs({constant[0]: amplitude, vl2: vt2 / eps})
    buoy_mass = z1 * m_v * L                              # z_1 = M'/(m' L)
    omega1_squared = (vl2 * m_e * D) / (L * buoy_mass)    # EA/(L M'), EA = m_e D v_l^2
    integral = sp.integrate(k * shape, (s, 0, ell))
    equations = [
        (buoy_mass / m_e) * (-omega2) * shape.subs(s, ell)
        + vt2 * shape.diff(s).subs(s, ell),               # (25)
        G - (D / L) * (u1 - integral),                    # (27)
        (omega1_squared - omega2) * u1 - omega1_squared * integral,   # (28)
    ]
    equations = [sp.expand(e.subs(vl2, vt2 / eps)) for e in equations]
    unknowns = (amplitude, G, u1)
    matrix = sp.Matrix([[sp.diff(e, v) for v in unknowns] for e in equations])
    assert all(sp.simplify(e - sum(matrix[i, j] * v for j, v in enumerate(unknowns))) == 0
               for i, e in enumerate(equations))          # the system is linear and homogeneous
    return {"det": sp.simplify(matrix.det()), "shape": shape, "amplitude": amplitude, "G": G,
            "matrix": matrix}


def test_determinant_is_a_constant_multiple_of_the_characteristic(determinant):
    target = _characteristic_from_code_doc()
    ratio = sp.simplify(determinant["det"] / target)
    assert ratio.free_symbols.isdisjoint({eta, lam, eps})
    assert sp.simplify(ratio - D**2 * m_e * vt2**2 / (L**3 * m_v * z1)) == 0


def test_two_by_two_determinant_after_eliminating_the_buoy(determinant):
    """Eliminating u1^L with (28) leaves a 2x2 system in (A, G) whose determinant is F over
    the axial-resonance factor (eps z1 eta^2 - 1): the same roots except at the pole."""
    matrix = determinant["matrix"]
    # row 3 is (28): u1 = -(m31 A + m32 G)/m33; substitute into rows 1 and 2
    reduced = sp.Matrix(2, 2, lambda i, j: matrix[i, j] - matrix[i, 2] * matrix[2, j]
                        / matrix[2, 2])
    ratio = sp.simplify(reduced.det() * (eps * z1 * eta**2 - 1) / _characteristic_from_code_doc())
    assert ratio.free_symbols.isdisjoint({eta, lam})
    assert ratio != 0


def test_ocr_eq30_read_with_ea_over_p_is_the_derived_equation():
    target = _characteristic_from_code_doc()
    assert sp.expand(z1 * _eq30_ocr(1 / eps, 1 / eps) - target) == 0
    # the other reading of the garbled ratios (v_t^2/v_l^2 = eps) is a different equation
    assert sp.expand(z1 * _eq30_ocr(eps, eps) - target) != 0


@pytest.fixture(scope="module")
def exact_characteristic():
    return sp.lambdify((eta, lam, z1, eps), _characteristic_from_code_doc(), "mpmath")


def test_code_characteristic_matches_derivation_at_random_points(exact_characteristic):
    """modes.in_plane_characteristic vs the derived F in 40-digit arithmetic."""
    rng = np.random.default_rng(20240601)
    terms = sp.Add.make_args(sp.expand(_characteristic_from_code_doc()))
    scale_function = sp.lambdify((eta, lam, z1, eps), sum(sp.Abs(term) for term in terms),
                                 "mpmath")
    worst = 0.0
    with mpmath.workdps(40):
        for _ in range(400):
            e = rng.uniform(0.05, 300.0)
            lam_value = rng.uniform(0.0, 30.0 * math.pi)
            z1_value = 10.0**rng.uniform(-3, 3)
            eps_value = 10.0**rng.uniform(-6, -1)
            exact = exact_characteristic(mpmath.mpf(e), mpmath.mpf(lam_value),
                                         mpmath.mpf(z1_value), mpmath.mpf(eps_value))
            scale = scale_function(mpmath.mpf(e), mpmath.mpf(lam_value), mpmath.mpf(z1_value),
                                   mpmath.mpf(eps_value))
            code = modes.in_plane_characteristic(e, lam_value**2, z1_value, eps_value)
            worst = max(worst, float(abs(code - exact) / scale))
    print(f"max |code - exact| / sum|terms| over 400 random points: {worst:.2e}")
    assert worst < 1e-13


def _worst_root_error(exact_characteristic, lam_over_pi, z1_value, eps_value=3.68e-4):
    """Largest relative error of the three lowest roots of eq (30) against the derived F's
    roots to 60 digits (each found from the code's)."""
    roots = modes.in_plane_eigenvalues((lam_over_pi * math.pi)**2, z1_value, eps_value,
                                       count=3)
    worst = 0.0
    with mpmath.workdps(60):
        arguments = (mpmath.mpf(lam_over_pi) * mpmath.pi, mpmath.mpf(z1_value),
                     mpmath.mpf(eps_value))
        for root in roots:
            exact = mpmath.findroot(lambda e: exact_characteristic(e, *arguments),
                                    mpmath.mpf(float(root)), tol=mpmath.mpf(10)**-55)
            worst = max(worst, float(abs(exact - root) / abs(exact)))
    return worst


@pytest.mark.parametrize("lam_over_pi", [0.3, 1.0, 10.0])
def test_in_plane_roots_against_60_digits_up_to_the_largest_mass_ratio(exact_characteristic,
                                                                       lam_over_pi):
    """Eq (30)'s lowest roots lose digits as z_1 grows (terms of size z_1 eta^2 cancel):
    within 1e-7 up to MAX_MASS_RATIO, the largest the monitor takes; a thousand times
    beyond it the error is a hundred times larger at least -- the reason for the bound."""
    from cable_buoy_ros.physics import MAX_MASS_RATIO
    errors = [_worst_root_error(exact_characteristic, lam_over_pi, z1_value)
              for z1_value in (1.0, 1e3, MAX_MASS_RATIO, 1e3 * MAX_MASS_RATIO)]
    print(f"lambda/pi {lam_over_pi}: worst relative root errors at z1 = 1, 1e3, 1e5, 1e8: "
          + ", ".join(f"{e:.1e}" for e in errors))
    assert errors[0] < 1e-13 and errors[1] < 1e-10
    assert errors[2] < 1e-7
    assert errors[3] > 100 * errors[2]


def test_swapped_reading_would_give_other_roots():
    """Negative control: eq (30) with eps in place of 1/eps does not have the code's roots."""
    lam2, z1_value, eps_value = (6 * math.pi)**2, 1.0, 3.7e-4
    roots = modes.in_plane_eigenvalues(lam2, z1_value, eps_value, count=8)
    swapped = sp.lambdify(eta, (z1 * _eq30_ocr(eps, eps)).subs(
        {lam: 6 * sp.pi, z1: z1_value, eps: eps_value}), "numpy")
    target = sp.lambdify(eta, _characteristic_from_code_doc().subs(
        {lam: 6 * sp.pi, z1: z1_value, eps: eps_value}), "numpy")
    grid = np.linspace(1e-3, roots[-1] * 1.05, 400001)
    values = target(grid)
    changes = grid[np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))]
    np.testing.assert_allclose(changes[:8], roots, rtol=1e-4)   # the derived F has these roots
    values = swapped(grid)
    changes = grid[np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))]
    assert len(changes) >= 8
    assert np.max(np.abs(changes[:8] / roots - 1)) > 0.05       # the swapped reading does not


# ------------------------------------------------- limits (32), (34), (35)
def test_light_buoy_limit_eq34():
    """z1 -> 0: F -> eta cos(eta)/eps, so cos(eta) = 0 (eq 34)."""
    limit = sp.limit(_characteristic_from_code_doc(), z1, 0)
    assert sp.simplify(limit - eta * sp.cos(eta) / eps) == 0
    expected = (np.arange(1, 31) - 0.5) * math.pi
    for lam_over_pi in (0.0, 2.0, 10.0):
        roots = modes.in_plane_eigenvalues((lam_over_pi * math.pi)**2, 0.0, 3.7e-4, count=30)
        np.testing.assert_allclose(roots, expected, rtol=1e-12)
        np.testing.assert_allclose(modes.out_of_plane_eigenvalues(0.0, count=30), expected,
                                   rtol=1e-12)


def _eq35(eta_value, lam2):
    """eta (eta^2 - lambda^2) cos(eta/2) + 2 lambda^2 sin(eta/2) = 0, i.e. eq (35) times
    -lambda^2 cos(eta/2)."""
    return eta_value * (eta_value**2 - lam2) * mpmath.cos(eta_value / 2) \
        + 2 * lam2 * mpmath.sin(eta_value / 2)


def _independent_fixed_fixed_roots(lam2, count):
    """Antisymmetric 2 n pi and the sign changes of eq (35), refined by mpmath (no code used)."""
    roots = [2 * n * math.pi for n in range(1, count + 1)]
    grid = np.linspace(1e-6, (2 * count + 2) * math.pi, 40000 * (count + 1))
    values = np.array([float(_eq35(mpmath.mpf(x), lam2)) for x in grid[::20]])
    coarse = grid[::20]
    for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0):
        roots.append(float(mpmath.findroot(lambda x: _eq35(x, lam2), (coarse[i], coarse[i + 1]),
                                           solver="anderson")))
    exact_zero = [x for x, v in zip(coarse, values) if v == 0.0]
    roots += exact_zero
    return np.sort(roots)[:count]


def test_heavy_buoy_limit_eq35_and_antisymmetric_roots():
    """z1 -> inf: F/z1^2 -> 2 eta sin(eta/2) [eta (eta^2 - lambda^2) cos(eta/2) + 2 lambda^2
    sin(eta/2)]: antisymmetric 2 n pi and symmetric eq (35)."""
    limit = sp.limit(_characteristic_from_code_doc() / z1**2, z1, sp.oo)
    symmetric = eta * (eta**2 - lam**2) * sp.cos(eta / 2) + 2 * lam**2 * sp.sin(eta / 2)
    assert sp.simplify(sp.expand_trig(limit - 2 * eta * sp.sin(eta / 2) * symmetric)) == 0
    # divided by -lambda^2 cos(eta/2) it is eq (35): eta - eta^3/lambda^2 = 2 tan(eta/2)
    eq35 = eta - eta**3 / lam**2 - 2 * sp.tan(eta / 2)
    assert sp.simplify(symmetric / (-lam**2 * sp.cos(eta / 2)) - eq35) == 0
    for lam_over_pi in (0.5, 1.0, 3.0, 6.0, 10.0):
        lam2 = (lam_over_pi * math.pi)**2
        expected = _independent_fixed_fixed_roots(lam2, 12)
        roots = modes.in_plane_eigenvalues(lam2, math.inf, 3.7e-4, count=12)
        np.testing.assert_allclose(roots, expected, rtol=1e-10)


def test_out_of_plane_eq32_from_eq23_and_eq26():
    ell = L / D
    phi = eta / ell
    omega2 = phi**2 * m_e * vt2 / (m_v * D)
    X = sp.Function("X")
    solution = sp.dsolve(sp.Eq(-(m_v / m_e) * D * omega2 * X(s), vt2 * X(s).diff(s, 2)),
                         X(s), ics={X(0): 0}).rhs                       # (23), (24)
    constant = [c for c in solution.free_symbols if c.name.startswith("C")][0]
    shape = solution.subs(constant, 1)
    assert sp.simplify(shape - sp.sin(eta * s / ell)) == 0                  # (33)
    buoy = (z1 * m_v * L / m_e) * (-omega2) * shape.subs(s, ell) \
        + vt2 * shape.diff(s).subs(s, ell)                                  # (26)
    eq32 = sp.cos(eta) - z1 * eta * sp.sin(eta)
    assert sp.simplify(buoy / eq32 - vt2 * eta * D / L) == 0
    # numeric: the code's roots solve it and interlace with (n - 1) pi < eta_n < (n - 1/2) pi
    for z1_value in (0.01, 0.3, 3.44, 100.0):
        roots = modes.out_of_plane_eigenvalues(z1_value, count=40)
        n = np.arange(1, 41)
        assert np.all(roots > (n - 1) * math.pi) and np.all(roots < (n - 0.5) * math.pi)
        residual = np.cos(roots) - z1_value * roots * np.sin(roots)
        assert np.max(np.abs(residual) / (1 + z1_value * roots)) < 1e-13


# ------------------------------------------------- mode shape (31)
def test_derived_mode_shape_is_eq31(determinant):
    """From (25): A/C equals eq (31)'s coefficient c, so X2 = C [cos + c sin - 1]."""
    shape, amplitude, G = determinant["shape"], determinant["amplitude"], determinant["G"]
    ell = L / D
    cosine_part = sp.expand(shape).coeff(sp.cos(eta * s / ell))             # C
    assert sp.simplify(shape.subs(amplitude, 0) - cosine_part * (sp.cos(eta * s / ell) - 1)) \
        == 0
    row = determinant["matrix"].row(0)
    # (25) in terms of A and C: row[0] A + row[1] G = 0 and G = C / (dC/dG)
    ratio = sp.simplify(-row[1] / row[0] / sp.diff(cosine_part, G))         # A / C
    assert ratio.free_symbols == {eta, z1}
    c31 = (z1 * eta * sp.tan(eta / 2) - 1) * sp.tan(eta) / (z1 * eta * sp.tan(eta) - 1)
    derived = sp.lambdify((eta, z1), ratio, "mpmath")
    printed = sp.lambdify((eta, z1), c31, "mpmath")
    rng = np.random.default_rng(7)
    with mpmath.workdps(50):
        for _ in range(50):
            point = (mpmath.mpf(rng.uniform(0.1, 40)), mpmath.mpf(10**rng.uniform(-2, 2)))
            assert abs(derived(*point) - printed(*point)) \
                < mpmath.mpf(10)**-40 * (1 + abs(printed(*point)))


@pytest.mark.parametrize("lam_over_pi,z1_value", [(10.0, 0.1), (10.0, 1.0), (2.0, 30.0),
                                                  (0.8, 1.0), (6.0, 100.0)])
def test_code_mode_shape_matches_eq31(lam_over_pi, z1_value):
    lam2, eps_value = (lam_over_pi * math.pi)**2, 3.7e-4
    roots = modes.in_plane_eigenvalues(lam2, z1_value, eps_value, count=12)
    xi = np.linspace(0.0, 1.0, 401)
    checked = 0
    for root in roots:
        denominator = z1_value * root * math.tan(root) - 1
        if abs(math.cos(root)) < 1e-3 or abs(math.cos(root / 2)) < 1e-3 or abs(denominator) < 1e-3:
            continue                                   # eq (31) is 0/0 or infinite here
        c = (z1_value * root * math.tan(root / 2) - 1) * math.tan(root) / denominator
        eq31 = np.cos(root * xi) + c * np.sin(root * xi) - 1
        eq31 /= eq31[np.argmax(np.abs(eq31))]
        code = modes.in_plane_mode_shape(root, lam2, z1_value, eps_value, xi)
        code = code / code[np.argmax(np.abs(eq31))]
        np.testing.assert_allclose(code, eq31, atol=1e-7)
        checked += 1
    assert checked >= 4
