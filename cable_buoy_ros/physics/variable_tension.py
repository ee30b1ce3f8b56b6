"""Natural frequencies with the tension and curvature of the numerical equilibrium.

The paper freezes ``P`` and ``K`` at their buoy values (its footnote and
ref [4] allow them to vary).  This model keeps eqs (22)–(28) but with
``P(S)`` and ``K(S)`` of the numerical equilibrium:

* out of plane: ``m' U_3,tt = (P U_3,S),S`` with ``M' U_3,tt = -P^L U_3,S`` at the buoy;
* in plane: the same string plus ``EA K(S) h`` with the uniform dynamic
  strain ``h = (U_1^L - int K U_2 dS) / L`` and the buoy's tangential
  equation ``M' U_1,tt = -EA h``.

Discretisation: Rayleigh–Ritz in the taut model's out-of-plane modes
``sin(eta_j S / L)`` (eq 33), which are exact for uniform tension and
orthogonal in the mass inner product including the buoy, so the mass
matrix is diagonal and the stiffness matrix is ``int P phi_i' phi_j' dS``
by Gauss–Legendre quadrature.  The in-plane problem is the string plus a
rank-one stretching term and the buoy's axial degree of freedom; its
frequencies solve the secular equation

    1/(EA/L) - 1/(M' omega^2) + sum_j c_j^2 / (omega_j^2 - omega^2) = 0,

``c_j = int K v_j dS`` over the mass-normalised string modes ``v_j``, with
the modes beyond the basis replaced by their static contribution
``int (int_S^L K)^2 / P dS - sum_j c_j^2 / omega_j^2``.  The left side
increases between consecutive string frequencies, so each bracket holds
exactly one in-plane frequency, as in the taut model.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.linalg import eigh

from .equilibrium import Equilibrium, cumulative_integral
from .modes import out_of_plane_eigenvalues
from .parameters import SystemParameters
from .roots import bracketed_newton

__all__ = ["variable_tension_eigenvalues", "default_basis_size"]


def default_basis_size(mode_count: int) -> int:
    """Ritz basis size for ``mode_count`` converged modes (see the mesh-convergence test)."""
    return int(math.ceil(1.25 * mode_count)) + 32


def variable_tension_eigenvalues(system: SystemParameters, equilibrium: Equilibrium,
                                 count: int, basis_size: int | None = None):
    """Lowest in-plane and out-of-plane eigenvalues with P(S) and K(S).

    Parameters
    ----------
    system : SystemParameters
    equilibrium : Equilibrium
        A single (not swept) equilibrium; its tension, tension slope
        ``m_e g sin(theta)`` and curvature are interpolated along the cable.
    count : int
        Number of modes of each family.
    basis_size : int, optional
        Ritz basis size, default ``default_basis_size(count)``.

    Returns
    -------
    in_plane, out_of_plane : ndarray
        Non-dimensional frequencies eta = omega L sqrt(m' / P^L), the same
        scale as the taut model, so ``f = eta * frequency_scale``.
    """
    basis_size = max(basis_size or default_basis_size(count), count + 1)
    length = system.cable.length
    tension_buoy = float(equilibrium.tension_at_buoy)
    virtual_mass = system.cable_virtual_mass_per_length
    buoy_mass = system.buoy_virtual_mass

    xi, weights, values, slopes = _ritz_basis(system.mass_ratio, basis_size, length,
                                              virtual_mass, buoy_mass)
    arc_length = xi * length
    tension, curvature, load_above = _profiles(system, equilibrium, arc_length)
    stiffness = slopes.T @ ((weights * length * tension)[:, None] * slopes)
    omega_squared, vectors = eigh(stiffness, driver="evd")
    frequency_unit = tension_buoy / (virtual_mass * length**2)      # omega^2 per eta^2
    out_of_plane = np.sqrt(omega_squared[:count] / frequency_unit)

    # Stretching coupling c_j = int K v_j dS of each string mode v_j.
    basis_coupling = values.T @ (weights * length * curvature)
    coupling = vectors.T @ basis_coupling
    # Modes beyond the basis enter with their static share: the static compliance
    # int (int_S^L K)^2 / P dS is sum_j c_j^2 / omega_j^2 over all modes.  (Their next term,
    # omega^2 sum c_j^2 / omega_j^4 from the static deflection's mass norm, is not used: the
    # Ritz vectors' share of that norm converges only linearly and spoils the result.)
    static = np.sum(weights * length * load_above**2 / tension)
    residual = static - np.sum(coupling**2 / omega_squared)
    axial_compliance = length / system.cable.axial_stiffness

    if buoy_mass == 0.0:
        # A massless buoy cannot resist the cable's axial motion (M' U_1,tt = -EA h forces
        # h = 0): the stretching coupling vanishes and the in-plane modes are the string's,
        # the limit of the roots below as M' -> 0 (each tends to its bracket's upper pole).
        return out_of_plane.copy(), out_of_plane
    # Secular function in u = eta^2: G(u) = C + sum_j W_j / (U_j - u), with the buoy's axial
    # inertia as the pole at u = 0 (weight 1/(M' omega^2 per eta^2)) and the string modes above.
    poles = np.concatenate([[0.0], omega_squared / frequency_unit])
    pole_weights = np.concatenate([[1.0 / (buoy_mass * frequency_unit)],
                                   coupling**2 / frequency_unit])
    constant = axial_compliance + residual
    axial_u = 1.0 / (buoy_mass * frequency_unit * axial_compliance)
    in_plane = np.sqrt(_secular_roots(poles, pole_weights, constant, count, axial_u))
    return in_plane, out_of_plane


@lru_cache(maxsize=4)
def _ritz_basis(mass_ratio: float, basis_size: int, length: float, virtual_mass: float,
                buoy_mass: float):
    """Quadrature nodes and weights on [0, 1], and the mass-normalised basis and its slopes
    there (points x basis): they depend on the parameter set alone, not on the current, and
    cost half an update (kept for the few mode-count levels in use; read-only)."""
    basis_eta = out_of_plane_eigenvalues(mass_ratio, count=basis_size)
    # Products of basis slopes oscillate up to 2 eta_max over the cable.
    xi, weights = _gauss_legendre(32 * (int(basis_eta[-1]) // 32 + 2))
    # Basis phi_j(xi) = sin(eta_j xi); generalised mass per mode (diagonal by orthogonality).
    phase = np.multiply.outer(xi, basis_eta)
    modal_mass = virtual_mass * length * (0.5 - np.sin(2 * basis_eta) / (4 * basis_eta)) \
        + buoy_mass * np.sin(basis_eta)**2
    scale = 1.0 / np.sqrt(modal_mass)
    values = np.sin(phase) * scale                                  # phi_j, mass-normalised
    slopes = np.cos(phase) * (basis_eta * scale / length)           # d phi_j / dS
    for array in (values, slopes):
        array.flags.writeable = False
    return xi, weights, values, slopes


def _secular_roots(poles, pole_weights, constant, count, axial_u):
    """The root of ``C + sum_j W_j / (U_j - u)`` between each pair of consecutive poles.

    Solved as ``(b - u)(u - a) G(u)``, which removes the bracket's own poles a and b: it is
    finite at both ends with signs -W_a (b - a) and +W_b (b - a), so Newton starts well
    from the end the mode leans to (as in the taut model) and converges in a few steps.
    """
    columns = np.arange(count)
    lower, upper = poles[columns], poles[columns + 1]
    weight_lower, weight_upper = pole_weights[columns], pole_weights[columns + 1]
    rest_weights = np.repeat(pole_weights[:, None], count, axis=1)
    rest_weights[columns, columns] = 0.0
    rest_weights[columns + 1, columns] = 0.0

    def rest(u):
        difference = poles[:, None] - u
        difference[columns, columns] = 1.0
        difference[columns + 1, columns] = 1.0
        inverse = rest_weights / difference
        return constant + np.sum(inverse, axis=0), np.sum(inverse / difference, axis=0)

    def function(u):
        rest_value, rest_slope = rest(u)
        above, below = u - lower, upper - u
        value = below * above * rest_value - weight_lower * below + weight_upper * above
        slope = (below - above) * rest_value + below * above * rest_slope \
            + weight_lower + weight_upper
        return value, slope

    width = upper - lower
    from_upper = upper - weight_upper * width / (weight_lower + weight_upper
                                                 - width * rest(upper)[0])
    from_lower = lower + weight_lower * width / (weight_lower + weight_upper
                                                 + width * rest(lower)[0])
    guess = np.where(upper <= axial_u, from_upper,
                     np.where(lower >= axial_u, from_lower, axial_u))
    guess = np.where(np.isfinite(guess), guess, 0.5 * (lower + upper))
    return bracketed_newton(function, lower, upper, -1.0, guess=guess)


def _profiles(system, equilibrium, arc_length):
    """P, K and ``int_S^L K dS'`` at ``arc_length``, fourth-order accurate.

    Cubic Hermite interpolation of the equilibrium grid with the slopes of
    eqs (15)-(16), P' = m_e g sin(theta) and K' = 2 K sin(theta) (q cos(theta)
    - m_e g) / P, and the exact integral of that cubic.
    """
    weight = system.cable_wet_weight_per_length
    drag = system.cable_drag_per_length(float(equilibrium.speed))
    grid, tension, angle, curvature = (equilibrium.arc_length, equilibrium.tension,
                                       equilibrium.angle, equilibrium.curvature)
    sin_angle = np.sin(angle)
    curvature_slope = 2.0 * curvature * sin_angle * (drag * np.cos(angle) - weight) / tension
    integral = cumulative_integral(curvature, grid, curvature_slope)
    return (CubicHermiteSpline(grid, tension, weight * sin_angle)(arc_length),
            CubicHermiteSpline(grid, curvature, curvature_slope)(arc_length),
            CubicHermiteSpline(grid, integral[-1] - integral, -curvature)(arc_length))


@lru_cache(maxsize=16)
def _gauss_legendre(points: int):
    """Gauss–Legendre nodes and weights on [0, 1] (cached: computing them costs more than
    the rest of an update)."""
    nodes, weights = np.polynomial.legendre.leggauss(points)
    return 0.5 * (nodes + 1.0), 0.5 * weights

