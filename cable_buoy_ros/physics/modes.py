"""Natural frequencies and mode shapes of the taut cable–buoy model (sections 4–5).

The paper's model holds the tension and curvature at their buoy values
``P^L`` and ``K^L``.  In the non-dimensional frequency ``eta = L phi / D``
every natural frequency is ``f = eta / (2 pi L) * sqrt(P^L / m')`` and the
normalisation of Figs 4, 5 and 9 is ``omega / omega_s = eta / pi``.

Eq (30) as printed is garbled by the OCR: its two velocity ratios are both
``v_l^2 / v_t^2 = EA / P^L = 1 / eps`` (``v_t^2 = P/(m_e D)`` is the
tension wave speed squared over D, ``v_l^2 = EA/(m_e D)`` the axial one), and
eq (22) must read ``v_t^2 u_2,ss + v_l^2 k G(t)``.  The test suite derives
eq (30) symbolically from eqs (22)–(28) and checks limits (34) and (35).

Root finding rests on interlacing: the in-plane problem is the
out-of-plane one (string with end mass) plus a rank-one stretching term and
the buoy's tangential degree of freedom, so its n-th eigenvalue lies between
the (n-1)-th and n-th out-of-plane ones (eta_0 = 0).  Each bracket holds
exactly one root and the signs at its ends are known, so no root is missed
or doubled, through curve veering and across the buoy's axial resonance
``omega_1 = sqrt(EA/(L M'))`` alike.

The brackets also make any mode number solvable on its own (``modes=``):
out-of-plane root n needs only its bracket ``((n-1) pi, (n-1/2) pi)``,
in-plane root n only out-of-plane roots n-1 and n.  Each root is iterated
until it alone has converged, so it is the same number whichever other
roots are solved with it.  The out-of-plane roots depend on z_1 alone:
:class:`InPlaneRoots` keeps them, with the in-plane characteristic at the
bracket ends, for any number of currents.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .equilibrium import Equilibrium
from .parameters import SystemParameters
from .roots import bracketed_newton

__all__ = [
    "ModalParameters",
    "modal_parameters",
    "in_plane_characteristic",
    "out_of_plane_characteristic",
    "InPlaneRoots",
    "in_plane_brackets",
    "in_plane_eigenvalues",
    "out_of_plane_eigenvalues",
    "in_plane_mode_shape",
    "out_of_plane_mode_shape",
]


@dataclass(frozen=True)
class ModalParameters:
    """Parameters of eqs (22)–(33) at one equilibrium.

    Attributes
    ----------
    tension : P^L [N]
    curvature : K^L [1/m]
    lambda_squared : lambda^2 = (K^L L)^2 EA / P^L, the cable parameter
    mass_ratio : z_1 = M' / (m' L)
    strain : eps = P^L / EA
    frequency_scale : sqrt(P^L / m') / (2 pi L), Hz per unit of eta
    """

    tension: float
    curvature: float
    lambda_squared: float
    mass_ratio: float
    strain: float
    frequency_scale: float

    @property
    def lambda_over_pi(self):
        """lambda / pi, the abscissa of Fig. 4."""
        return np.sqrt(self.lambda_squared) / math.pi


def modal_parameters(system: SystemParameters, equilibrium: Equilibrium) -> ModalParameters:
    """Modal parameters at the buoy end of an equilibrium (vectorised over speeds)."""
    tension = equilibrium.tension_at_buoy
    curvature = equilibrium.curvature_at_buoy
    length = system.cable.length
    stiffness = system.cable.axial_stiffness
    return ModalParameters(
        tension=tension,
        curvature=curvature,
        lambda_squared=(curvature * length)**2 * stiffness / tension,
        mass_ratio=system.mass_ratio,
        strain=tension / stiffness,
        frequency_scale=np.sqrt(tension / system.cable_virtual_mass_per_length)
        / (2.0 * math.pi * length),
    )


def out_of_plane_characteristic(eta, mass_ratio):
    """Left side of eq (32) as ``cos(eta) - z_1 eta sin(eta)``."""
    return np.cos(eta) - mass_ratio * eta * np.sin(eta)


def in_plane_characteristic(eta, lambda_squared, mass_ratio, strain):
    """``z_1`` times the left side of eq (30), an entire function of eta.

    Factored as ``eta (beta - z_1 eta^2) D_3(eta) + z_1 lambda^2 Q(eta)`` with
    ``beta = 1/eps``, ``D_3`` the out-of-plane function of eq (32) and
    ``Q = eta cos - sin - z_1 eta^2 sin + 2 z_1 eta (1 - cos)``; expanding
    it gives eq (30) term by term.
    """
    eta = np.asarray(eta, float)
    return _in_plane_terms(eta, np.sin(eta), np.cos(eta), mass_ratio * lambda_squared,
                           1.0 / strain, mass_ratio, order=0)[0]


def _in_plane_basis(eta, sin, cos, mass_ratio, order):
    """:func:`in_plane_characteristic` as ``beta X + Y + z_1 lambda^2 Z``, and derivatives.

    ``X = eta D_3``, ``Y = -z_1 eta^2 X``, ``Z = Q``: linear in beta and
    lambda^2, so at the bracket ends, which are the same for every current,
    the basis is computed once.  Returns ``[(X, Y, Z), (X', Y', Z'), ...]``
    up to derivative ``order``.  (Written out in eq (30)'s cos and sin terms
    it would lose a further digit to cancellation at the small roots of a
    heavy buoy.)
    """
    z1 = mass_ratio
    z1_eta = eta * z1
    z1_eta_squared = z1_eta * eta
    out_of_plane = cos - z1_eta * sin                                    # D_3
    one_minus_cos = 1.0 - cos
    string = eta * out_of_plane
    twice_z1_eta = z1_eta * 2.0
    basis = [(string, string * -z1_eta_squared,
              eta * cos - sin - z1_eta_squared * sin + twice_z1_eta * one_minus_cos)]
    if order >= 1:
        out_of_plane_slope = sin * -(1.0 + z1) - z1_eta * cos
        string_slope = out_of_plane + eta * out_of_plane_slope
        basis.append((string_slope,
                      string_slope * -z1_eta_squared - twice_z1_eta * string,
                      z1 * 2.0 * one_minus_cos - eta * sin - z1_eta_squared * cos))
    if order >= 2:
        out_of_plane_curvature = z1_eta * sin - cos * (1.0 + 2.0 * z1)
        string_curvature = out_of_plane_slope * 2.0 + eta * out_of_plane_curvature
        basis.append((string_curvature,
                      string_curvature * -z1_eta_squared - twice_z1_eta * 2.0 * string_slope
                      - string * (2.0 * z1),
                      (z1_eta_squared + (2.0 * z1 - 1.0)) * sin
                      - eta * cos * (1.0 + 2.0 * z1)))
    return basis


def _in_plane_terms(eta, sin, cos, coupling, beta, mass_ratio, order):
    """:func:`in_plane_characteristic` and its first ``order`` derivatives in eta.

    ``coupling`` is ``z_1 lambda^2`` and ``beta`` is ``1/eps``.
    """
    return [beta * x + y + coupling * z
            for x, y, z in _in_plane_basis(eta, sin, cos, mass_ratio, order)]


def _slope_coefficients(beta, coupling, mass_ratio):
    """Coefficients, fixed per root, of the first two derivatives of eq (30).

    Eq (30) as printed is ``A cos + B sin + C`` (times z_1) with
    ``A = eta (beta - z_1 eta^2 + z_1 lambda^2 (1 - 2 z_1))``,
    ``B = -(z_1 eta^2 (beta - z_1 eta^2) + z_1 lambda^2 (1 + z_1 eta^2))`` and
    ``C = 2 z_1^2 lambda^2 eta``, so ``F' = (A' + B) cos + (B' - A) sin + C'`` and
    ``F'' = (A'' + 2 B' - A) cos + (B'' - 2 A' - B) sin``, polynomials in eta
    times cos and sin.  In ``e = eta^2``:
    ``F' = (c0 + e (c1 + z_1^2 e)) cos + eta (s0 + z_1 (4 z_1 + 1) e) sin + C'``,
    ``F'' = eta (d0 + z_1 (8 z_1 + 1) e) cos + (t0 + e (t1 - z_1^2 e)) sin``;
    returns ``(c0, c1, s0, d0, t0, t1, C')``.
    """
    z1 = mass_ratio
    beta_and_coupling = beta + coupling
    return (beta - coupling * (2.0 * z1),
            (beta_and_coupling + 3.0) * -z1,
            beta * -(2.0 * z1 + 1.0) - coupling,
            beta * -(4.0 * z1 + 1.0) - coupling * (2.0 * z1 + 1.0) - z1 * 6.0,
            coupling * (2.0 * z1 - 1.0) - beta * (2.0 * z1 + 2.0),
            (beta_and_coupling + (12.0 * z1 + 6.0)) * z1,
            coupling * (2.0 * z1))


def _in_plane_halley(eta, beta, coupling, c0, c1, s0, d0, t0, t1, slope_constant, mass_ratio):
    """Value of eq (30) and the slope that makes the Newton step Halley's.

    The value from the factored form (accurate at small roots), the
    derivatives from :func:`_slope_coefficients`.  Halley's step
    ``-F / (F' - F F'' / (2 F'))`` is of third order; near the close root
    pairs of weak veering (a string mode next to the buoy's axial resonance)
    it converges in a few steps where Newton's creeps.
    """
    z1 = mass_ratio
    sin, cos = np.sin(eta), np.cos(eta)
    ((x, y, z),) = _in_plane_basis(eta, sin, cos, z1, order=0)
    value = beta * x + y + coupling * z
    e = eta * eta
    z1_squared = z1 * z1
    slope = (c0 + e * (c1 + e * z1_squared)) * cos \
        + eta * (s0 + e * (z1 * (4.0 * z1 + 1.0))) * sin + slope_constant
    curvature = eta * (d0 + e * (z1 * (8.0 * z1 + 1.0))) * cos \
        + (t0 + e * (t1 - e * z1_squared)) * sin
    return value, slope - value * curvature / (2.0 * slope)


def _out_of_plane_value_and_slope(eta, mass_ratio):
    sin, cos = np.sin(eta), np.cos(eta)
    return cos - mass_ratio * eta * sin, -(1.0 + mass_ratio) * sin - mass_ratio * eta * cos


def _fixed_fixed_symmetric(eta, lambda_squared):
    """Eq (35) as ``eta (eta^2 - lambda^2) cos(eta/2) + 2 lambda^2 sin(eta/2)``."""
    half_sin, half_cos = np.sin(0.5 * eta), np.cos(0.5 * eta)
    value = eta * (eta * eta - lambda_squared) * half_cos + 2.0 * lambda_squared * half_sin
    slope = (3.0 * eta * eta - lambda_squared) * half_cos \
        - 0.5 * eta * (eta * eta - lambda_squared) * half_sin + lambda_squared * half_cos
    return value, slope


def _mode_numbers(count, eta_max, modes, spacing_floor):
    """1-based mode numbers (last axis) from exactly one of count, eta_max and modes."""
    if sum(option is not None for option in (count, eta_max, modes)) != 1:
        raise ValueError("give exactly one of count, eta_max and modes")
    if modes is not None:
        numbers = np.asarray(modes)
        if numbers.ndim == 0 or not np.issubdtype(numbers.dtype, np.integer):
            raise ValueError("modes must be an array of integer mode numbers")
        if numbers.size and numbers.min() < 1:
            raise ValueError("mode numbers start at 1")
        return numbers
    if count is not None:
        if count < 0:
            raise ValueError(f"count = {count} must be >= 0")
        return np.arange(1, int(count) + 1)
    return np.arange(1, int(eta_max / spacing_floor) + 3)


def _take_modes(table, numbers):
    """``table[..., numbers - 1]`` with the leading axes of both broadcast."""
    if table.ndim == 1:
        return table[numbers - 1]
    shape = np.broadcast_shapes(table.shape[:-1] + (1,), numbers.shape)
    return np.take_along_axis(np.broadcast_to(table, shape[:-1] + table.shape[-1:]),
                              np.broadcast_to(numbers - 1, shape), axis=-1)


def out_of_plane_eigenvalues(mass_ratio, count=None, eta_max=None, modes=None):
    """Roots eta_n of eq (32), ``cos(eta) = z_1 eta sin(eta)``.

    For ``0 < z_1 < inf`` the n-th root lies in ``((n - 1) pi, (n - 1/2) pi)``,
    where ``cot(eta) - z_1 eta`` falls monotonically from +inf to
    -z_1 (n - 1/2) pi.  ``z_1 = 0`` gives the upper ends, eq (34),
    ``(n - 1/2) pi``; as ``z_1 -> inf`` the first root (the pendulum) falls to
    0 and the n-th to the lower end ``(n - 1) pi``, so the fixed-fixed string
    ``z_1 = inf`` is numbered from its first non-zero root, ``n pi``.

    Parameters
    ----------
    mass_ratio : float or ndarray
        z_1 >= 0 (inf allowed).
    count : int, optional
        The lowest ``count`` roots; the result has shape
        ``mass_ratio.shape + (count,)``.
    eta_max : float, optional
        Instead: all roots ``<= eta_max`` (scalar mass ratio only).
    modes : array_like of int, optional
        Instead: the roots of these 1-based mode numbers, listed along the
        last axis, whose leading axes broadcast with ``mass_ratio``'s; the
        result has shape ``broadcast(mass_ratio[..., None], modes)``.  Each
        root is the same, to the last bit, as in the ``count`` list.
    """
    mass_ratio = np.asarray(mass_ratio, float)
    numbers = _mode_numbers(count, eta_max, modes, math.pi)
    index = numbers.astype(float)
    z1 = mass_ratio[..., None]
    if np.all(np.isinf(mass_ratio)):
        roots = np.broadcast_to(index * math.pi,
                                np.broadcast_shapes(z1.shape, index.shape)).copy()
    else:
        lower = (index - 1.0) * math.pi
        upper = (index - 0.5) * math.pi
        sign = np.where(numbers % 2 == 1, 1.0, -1.0)     # sign of cos just above (n - 1) pi
        # cot(eta) = z_1 eta: eta - (n-1) pi ~ atan(1 / (z_1 (n-1) pi)) for n > 1, and for
        # n = 1 a blend of the pendulum root 1/sqrt(z_1) and pi/2 at z_1 = 0
        with np.errstate(divide="ignore"):
            guess = np.where(index > 1, lower + np.arctan(1.0 / (z1 * lower)),
                             1.0 / np.sqrt(z1 + 4.0 / math.pi**2))
        roots = bracketed_newton(_out_of_plane_value_and_slope, lower, upper, sign,
                                 guess=guess, args=(z1,))
        roots = np.where(z1 == 0.0, upper, roots)
    if eta_max is not None:
        roots = roots[roots <= eta_max]
    return roots


def in_plane_brackets(out_of_plane, mass_ratio):
    """Interlacing brackets ``[lower, upper]`` of the in-plane roots, from the out-of-plane ones.

    For ``z_1 < inf`` in-plane root n lies between out-of-plane roots n-1 and
    n (root 0 = 0, see the module notes), so ``out_of_plane`` holding roots
    1..M gives the brackets of modes 1..M.  For ``z_1 = inf`` the first two
    in-plane roots have gone to 0 with the pendulum, the fixed-fixed in-plane
    root n (the (n+2)-th at large z_1) lies between string roots n and n+1
    (``n pi``, ``(n+1) pi``): modes 1..M-1.

    Parameters
    ----------
    out_of_plane : ndarray
        Out-of-plane roots of modes 1..M along the last axis.
    mass_ratio : float or ndarray
        z_1, broadcast with the leading axes of ``out_of_plane``.

    Returns
    -------
    lower, upper : ndarray
        Closed bounds, the roots may sit on them (at lambda = 0 they do).
    """
    out_of_plane = np.asarray(out_of_plane, float)
    if np.all(np.isinf(mass_ratio)):
        return out_of_plane[..., :-1], out_of_plane[..., 1:]
    zero = np.zeros(out_of_plane.shape[:-1] + (1,))
    return np.concatenate([zero, out_of_plane[..., :-1]], -1), out_of_plane


def in_plane_eigenvalues(lambda_squared, mass_ratio, strain, count=None, eta_max=None,
                         modes=None, out_of_plane=None):
    """Roots eta_n of the in-plane characteristic equation (30).

    Each root is found in its own interlacing bracket between consecutive
    out-of-plane roots of eq (32) (:func:`in_plane_brackets`), so the list is
    complete and free of spurious roots for any lambda^2 >= 0, z_1 >= 0 and
    eps > 0; ``z_1 = inf`` gives the fixed-fixed limit, eq (35) together with
    the antisymmetric roots 2 m pi.

    Parameters
    ----------
    lambda_squared, mass_ratio, strain : float or ndarray
        lambda^2, z_1 and eps = P^L/EA, broadcast together.
    count : int, optional
        The lowest ``count`` roots; the result has shape
        ``broadcast shape + (count,)``.
    eta_max : float, optional
        Instead: all roots ``<= eta_max`` (scalar inputs only).
    modes : array_like of int, optional
        Instead: the roots of these 1-based mode numbers along the last axis,
        leading axes broadcast with the parameters'.  A root needs only the
        out-of-plane roots at its own and the previous mode number, and is
        the same, to the last bit, as in the ``count`` list.
    out_of_plane : ndarray, optional
        Out-of-plane roots of modes 1..M (M at least the highest mode asked
        for) for this ``mass_ratio``, when the caller has them already (they
        are the brackets).
    """
    uniform_mass_ratio = np.ndim(mass_ratio) == 0
    lambda_squared, mass_ratio, strain = np.broadcast_arrays(
        np.asarray(lambda_squared, float), np.asarray(mass_ratio, float),
        np.asarray(strain, float))
    numbers = _mode_numbers(count, eta_max, modes, math.pi)
    highest = int(numbers.max()) if numbers.size else 0
    if highest == 0:
        roots = np.empty(np.broadcast_shapes(lambda_squared.shape + (1,), numbers.shape))
    elif np.all(np.isinf(mass_ratio)):
        roots = _take_modes(_fixed_fixed_in_plane(lambda_squared, highest), numbers)
    else:
        z1 = float(mass_ratio.flat[0]) if uniform_mass_ratio else mass_ratio
        if out_of_plane is None:
            out_of_plane = out_of_plane_eigenvalues(z1, count=highest)
        elif np.shape(out_of_plane)[-1] < highest:
            raise ValueError(f"out_of_plane holds {np.shape(out_of_plane)[-1]} roots, "
                             f"mode {highest} needs as many")
        out_of_plane = np.asarray(out_of_plane, float)[..., :highest]
        if uniform_mass_ratio and out_of_plane.ndim == 1:
            roots = InPlaneRoots(z1, out_of_plane)(lambda_squared, strain, numbers)
        else:
            ends = np.stack(np.broadcast_arrays(
                *(_take_modes(bound, numbers) for bound in in_plane_brackets(out_of_plane, z1))))
            coupling = (mass_ratio * lambda_squared)[..., None]
            beta = 1.0 / strain[..., None]
            z1 = mass_ratio[..., None]
            sign = np.where(numbers % 2 == 1, 1.0, -1.0)     # of D_3 inside the bracket
            roots = _solve_in_plane(sign, ends, np.array(_in_plane_terms(
                ends, np.sin(ends), np.cos(ends), coupling, beta, z1, order=2)), beta, coupling,
                z1)
    if eta_max is not None:
        roots = roots[roots <= eta_max]
    return roots


class InPlaneRoots:
    """Solver of eq (30) for one finite z_1, any lambda^2 and eps, any mode numbers.

    The brackets (the out-of-plane roots of modes 1..M) and the basis of
    the characteristic at their ends (:func:`_in_plane_basis`, linear in
    lambda^2 and 1/eps) depend on z_1 alone, so they are computed once and
    serve every current.

    Parameters
    ----------
    mass_ratio : float
        z_1 >= 0, finite.
    out_of_plane : ndarray
        Out-of-plane roots of modes 1..M for this z_1 (1-D).
    """

    def __init__(self, mass_ratio: float, out_of_plane):
        if not math.isfinite(mass_ratio):
            raise ValueError("InPlaneRoots needs a finite z_1 (z_1 = inf: in_plane_eigenvalues)")
        self.mass_ratio = float(mass_ratio)
        self.out_of_plane = np.asarray(out_of_plane, float)
        lower, upper = in_plane_brackets(self.out_of_plane, self.mass_ratio)
        self.ends = np.append(lower, upper[-1:])       # 0, then out-of-plane roots 1..M
        # axes: X, Y or Z; derivative order; bracket end
        self._end_basis = np.array(_in_plane_basis(self.ends, np.sin(self.ends),
                                                   np.cos(self.ends), self.mass_ratio,
                                                   order=2)).transpose(1, 0, 2)
        self._signs = np.where(np.arange(len(self.ends)) % 2 == 1, 1.0, -1.0)   # of D_3, by mode

    def __call__(self, lambda_squared, strain, modes):
        """Roots of the 1-based ``modes`` (last axis, at most M; leading axes broadcast with
        those of ``lambda_squared`` and ``strain``)."""
        coupling = self.mass_ratio * np.asarray(lambda_squared, float)[..., None]
        beta = 1.0 / np.asarray(strain, float)[..., None]
        numbers = np.asarray(modes)
        if numbers.shape[:-1] != beta.shape[:-1]:
            numbers = np.broadcast_to(numbers, np.broadcast_shapes(beta.shape, numbers.shape))
        ends = np.array([numbers - 1, numbers])          # lower and upper end of each bracket
        x, y, z = self._end_basis[..., ends]
        return _solve_in_plane(self._signs[numbers], self.ends[ends], beta * x + y + coupling * z,
                               beta, coupling, self.mass_ratio)


def _solve_in_plane(sign, ends, end_terms, beta, coupling, z1):
    """Eq (30) in brackets where ``D_3`` has ``sign``; ``ends`` stacks their lower and upper
    ends and ``end_terms`` the value and two derivatives there (axes: term, end, ...)."""
    guess = _in_plane_guess(ends, end_terms)
    args = (beta, coupling) + _slope_coefficients(beta, coupling, z1)
    if np.ndim(z1) == 0:
        def function(eta, *parameters):
            return _in_plane_halley(eta, *parameters, mass_ratio=z1)
    else:
        function, args = _in_plane_halley, args + (z1,)
    return bracketed_newton(function, ends[0], ends[1], sign, guess=guess, args=args)


_INWARD = np.array([1.0, -1.0])


def _in_plane_guess(ends, end_terms):
    """Start inside each bracket from the second-order Taylor models at its two ends.

    From each end, the root of the tangent parabola nearest that end on the
    bracket's side; of the two the one from the closer end (whose model is
    the better one) if both fall inside the bracket, else the one that does,
    else the secant of the end values.  Stretching pushes each string mode
    towards one end of its bracket, and near the buoy's axial resonance the
    root can sit anywhere in it, beside the neighbouring bracket's root: the
    parabola sees the curvature a Newton step from either end misses.
    """
    inward = _INWARD.reshape((2,) + (1,) * (ends.ndim - 1))
    steps = inward * _parabola_step(end_terms[0], end_terms[1] * inward, end_terms[2])
    lower, upper = ends
    starts = ends + steps
    inside = (starts > lower) & (starts < upper)
    values = end_terms[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        secant = lower - values[0] * (upper - lower) / (values[1] - values[0])
    take_lower = inside[0] & ~(inside[1] & (-steps[1] < steps[0]))
    guess = np.where(take_lower, starts[0], np.where(inside[1], starts[1], secant))
    return np.where(np.isfinite(guess), guess, (lower + upper) * 0.5)


def _parabola_step(value, slope, curvature):
    """Smallest root u >= 0 of ``value + slope u + curvature u^2 / 2``, where there is one.

    ``-2 value / (slope - sign(value) sqrt(slope^2 - 2 value curvature))``: of
    the two roots written without cancellation, the one that is non-negative
    and the smaller if both are; negative (or NaN) where neither is.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(slope * slope - value * curvature * 2.0)
        return value * -2.0 / (slope - np.copysign(root, value))


def _fixed_fixed_in_plane(lambda_squared, number):
    """z_1 -> inf: the lowest ``number`` of the antisymmetric roots 2 m pi and the symmetric
    roots of eq (35) in ((2m-1) pi, (2m+1) pi), sorted."""
    pairs = number // 2 + 1
    m = np.arange(1, pairs + 1, dtype=float)
    sign = np.where(m % 2 == 1, 1.0, -1.0)           # 2 lambda^2 sin(eta/2) at (2m - 1) pi
    lam2 = lambda_squared[..., None]
    symmetric = bracketed_newton(lambda eta: _fixed_fixed_symmetric(eta, lam2),
                                 (2 * m - 1) * math.pi, (2 * m + 1) * math.pi, sign)
    antisymmetric = np.broadcast_to(2 * m * math.pi, symmetric.shape)
    return np.sort(np.concatenate([symmetric, antisymmetric], -1), -1)[..., :number]


def out_of_plane_mode_shape(eta, xi):
    """Eq (33), ``X_3 = sin(eta xi)`` with ``xi = S / L``, scaled to unit maximum."""
    shape = np.sin(np.multiply.outer(np.asarray(eta, float), np.asarray(xi, float)))
    return shape / np.max(np.abs(shape), axis=-1, keepdims=True)


def in_plane_mode_shape(eta, lambda_squared, mass_ratio, strain, xi):
    """In-plane mode shape, eq (31), scaled to unit maximum; ``xi = S / L``.

    Eq (31) is ``cos(eta xi) + c sin(eta xi) - 1`` with
    ``c = [z_1 eta tan(eta/2) - 1] tan(eta) / [z_1 eta tan(eta) - 1]``, which
    is 0/0 at some roots; the same shape is taken here as the null vector of
    the boundary condition at the buoy and the stretching condition, so it
    holds at every root.
    """
    eta = np.asarray(eta, float)[..., None]
    xi = np.asarray(xi, float)
    z1 = mass_ratio
    beta = 1.0 / strain
    sin, cos = np.sin(eta), np.cos(eta)
    # Unknowns (particular amplitude c_p, sine amplitude b): X = c_p (1 - cos) + b sin
    boundary = np.concatenate([eta * sin - z1 * eta**2 * (1 - cos),
                               eta * cos - z1 * eta**2 * sin], -1)
    stretching = np.concatenate(
        [(beta - z1 * eta**2) + lambda_squared * z1 * (1 - sin / eta),
         lambda_squared * z1 * (1 - cos) / eta * np.ones_like(eta)], -1)
    row = np.where(np.linalg.norm(boundary, axis=-1, keepdims=True)
                   >= np.linalg.norm(stretching, axis=-1, keepdims=True), boundary, stretching)
    particular, sine = -row[..., 1:2], row[..., 0:1]
    shape = particular * (1.0 - np.cos(eta * xi)) + sine * np.sin(eta * xi)
    return shape / np.max(np.abs(shape), axis=-1, keepdims=True)
