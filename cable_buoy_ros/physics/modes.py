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
    return _in_plane_value_and_slope(np.asarray(eta, float), lambda_squared, mass_ratio,
                                     strain)[0]


def _in_plane_value_and_slope(eta, lambda_squared, mass_ratio, strain):
    beta = 1.0 / strain
    sin, cos = np.sin(eta), np.cos(eta)
    eta_squared = eta * eta
    out_of_plane = cos - mass_ratio * eta * sin
    out_of_plane_slope = -(1.0 + mass_ratio) * sin - mass_ratio * eta * cos
    stretching = eta * cos - sin - mass_ratio * eta_squared * sin \
        + 2.0 * mass_ratio * eta * (1.0 - cos)
    stretching_slope = -eta * sin - mass_ratio * eta_squared * cos \
        + 2.0 * mass_ratio * (1.0 - cos)
    axial = beta - mass_ratio * eta_squared
    coupling = mass_ratio * lambda_squared
    value = eta * axial * out_of_plane + coupling * stretching
    slope = (beta - 3.0 * mass_ratio * eta_squared) * out_of_plane \
        + eta * axial * out_of_plane_slope + coupling * stretching_slope
    return value, slope


def _fixed_fixed_symmetric(eta, lambda_squared):
    """Eq (35) as ``eta (eta^2 - lambda^2) cos(eta/2) + 2 lambda^2 sin(eta/2)``."""
    half_sin, half_cos = np.sin(0.5 * eta), np.cos(0.5 * eta)
    value = eta * (eta * eta - lambda_squared) * half_cos + 2.0 * lambda_squared * half_sin
    slope = (3.0 * eta * eta - lambda_squared) * half_cos \
        - 0.5 * eta * (eta * eta - lambda_squared) * half_sin + lambda_squared * half_cos
    return value, slope


def _mode_count(count, eta_max, spacing_floor):
    if (count is None) == (eta_max is None):
        raise ValueError("give exactly one of count and eta_max")
    if count is not None:
        if count < 0:
            raise ValueError(f"count = {count} must be >= 0")
        return int(count)
    return int(eta_max / spacing_floor) + 2


def out_of_plane_eigenvalues(mass_ratio, count=None, eta_max=None):
    """Lowest roots eta_n of eq (32), ``cos(eta) = z_1 eta sin(eta)``.

    The n-th root lies in ``((n - 1) pi, (n - 1/2) pi)``, where ``cot(eta) -
    z_1 eta`` falls monotonically from +inf to -z_1 (n - 1/2) pi.
    ``z_1 = 0`` gives eq (34), ``(n - 1/2) pi``; ``z_1 = inf`` the fixed-fixed
    string, ``n pi``.

    Parameters
    ----------
    mass_ratio : float or ndarray
        z_1 >= 0 (inf allowed).
    count : int, optional
        Number of roots; the result has shape ``mass_ratio.shape + (count,)``.
    eta_max : float, optional
        Instead of ``count``: all roots ``<= eta_max`` (scalar mass ratio only).
    """
    mass_ratio = np.asarray(mass_ratio, float)
    number = _mode_count(count, eta_max, math.pi)
    index = np.arange(1, number + 1, dtype=float)
    z1 = mass_ratio[..., None]
    if np.all(np.isinf(mass_ratio)):
        roots = np.broadcast_to(index * math.pi, z1.shape[:-1] + (number,)).copy()
    else:
        lower = (index - 1.0) * math.pi
        upper = (index - 0.5) * math.pi
        sign = np.where(index % 2 == 1, 1.0, -1.0)     # sign of cos just above (n - 1) pi

        def function(eta):
            sin, cos = np.sin(eta), np.cos(eta)
            return cos - z1 * eta * sin, -(1.0 + z1) * sin - z1 * eta * cos

        # cot(eta) = z_1 eta: eta - (n-1) pi ~ atan(1 / (z_1 (n-1) pi)) for n > 1, and for
        # n = 1 a blend of the pendulum root 1/sqrt(z_1) and pi/2 at z_1 = 0
        with np.errstate(divide="ignore"):
            guess = np.where(index > 1, lower + np.arctan(1.0 / (z1 * lower)),
                             1.0 / np.sqrt(z1 + 4.0 / math.pi**2))
        roots = bracketed_newton(function, lower, upper, sign, guess=guess)
        roots = np.where(z1 == 0.0, upper, roots)
    if eta_max is not None:
        roots = roots[roots <= eta_max]
    return roots


def in_plane_eigenvalues(lambda_squared, mass_ratio, strain, count=None, eta_max=None,
                         out_of_plane=None):
    """Lowest roots eta_n of the in-plane characteristic equation (30).

    Each root is found in its own interlacing bracket between consecutive
    out-of-plane roots of eq (32) (see the module notes), so the list is
    complete and free of spurious roots for any lambda^2 >= 0, z_1 >= 0 and
    eps > 0; ``z_1 = inf`` gives the fixed-fixed limit, eq (35) together with
    the antisymmetric roots 2 m pi.

    Parameters
    ----------
    lambda_squared, mass_ratio, strain : float or ndarray
        lambda^2, z_1 and eps = P^L/EA, broadcast together.
    count : int, optional
        Number of roots; the result has shape ``broadcast shape + (count,)``.
    eta_max : float, optional
        Instead of ``count``: all roots ``<= eta_max`` (scalar inputs only).
    out_of_plane : ndarray, optional
        The lowest ``count`` out-of-plane roots for this ``mass_ratio``, when
        the caller has them already (they are the brackets).
    """
    lambda_squared, mass_ratio, strain = np.broadcast_arrays(
        np.asarray(lambda_squared, float), np.asarray(mass_ratio, float),
        np.asarray(strain, float))
    number = _mode_count(count, eta_max, math.pi)
    if np.all(np.isinf(mass_ratio)):
        roots = _fixed_fixed_in_plane(lambda_squared, number)
    else:
        brackets = out_of_plane_eigenvalues(mass_ratio, count=number) \
            if out_of_plane is None else out_of_plane[..., :number]
        lower = np.concatenate([np.zeros(brackets.shape[:-1] + (1,)), brackets[..., :-1]], -1)
        index = np.arange(1, number + 1)
        sign = np.where(index % 2 == 1, 1.0, -1.0)   # sign of D_3 inside the bracket
        lam2, z1, eps = (a[..., None] for a in (lambda_squared, mass_ratio, strain))
        def function(eta):
            return _in_plane_value_and_slope(eta, lam2, z1, eps)

        with np.errstate(divide="ignore"):   # z_1 = 0: no buoy, the resonance is at infinity
            axial_eta = np.sqrt(1.0 / (eps * z1))
        guess = _in_plane_guess(function, lower, brackets, axial_eta)
        roots = bracketed_newton(function, lower, brackets, sign, guess=guess)
    if eta_max is not None:
        roots = roots[roots <= eta_max]
    return roots


def _in_plane_guess(function, lower, upper, axial_eta):
    """Newton step off the bracket end a mode leans to.

    Stretching couples the string modes to the buoy's axial resonance: below
    it they are pushed down, to the upper end of their bracket; above it up,
    to the lower end; the bracket holding it starts at the resonance.  The
    solver clips the guess to just inside the bracket, since the end itself
    may be a root of a factor (at lambda = 0 both ends are) and only an
    evaluation inside tells the sides apart.
    """
    below = upper <= axial_eta
    above = lower >= axial_eta
    end = np.where(below, upper, lower)
    value, slope = function(end)
    with np.errstate(divide="ignore", invalid="ignore"):
        stepped = end - value / slope
    guess = np.where(below | above, stepped, axial_eta)
    return np.where(np.isfinite(guess), guess, 0.5 * (lower + upper))


def _fixed_fixed_in_plane(lambda_squared, number):
    """z_1 -> inf: antisymmetric 2 m pi and symmetric roots of eq (35) in ((2m-1) pi, (2m+1) pi)."""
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
