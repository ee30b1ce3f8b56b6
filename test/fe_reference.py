"""Independent finite-element reference for the cable-buoy eigenproblems (eqs 22-28).

Nothing here comes from ``cable_buoy_ros.physics``: the linearised equations
are discretised from their energy (Hamilton's principle), in the
non-dimensional arc length ``xi = S / L`` and the non-dimensional frequency
``eta`` with ``omega^2 = eta^2 P^L / (m' L^2)``.

With ``X = U_2 / L`` (in plane), ``X = U_3 / L`` (out of plane),
``x_1 = U_1^L / L`` and ``y = sqrt(EA / P^L) x_1``:

* out of plane (eqs 23, 26)::

      stiffness  int_0^1 p X'^2 dxi
      mass       int_0^1 X^2 dxi + z_1 X(1)^2

* in plane (eqs 22, 25, 27, 28; the dynamic strain
  ``h = (U_1^L - int K U_2 dS) / L = sqrt(eps) (y - int c X dxi)``)::

      stiffness  int_0^1 p X'^2 dxi + (y - int_0^1 c X dxi)^2
      mass       int_0^1 X^2 dxi + z_1 X(1)^2 + z_1 eps y^2

  ``p = P(S)/P^L`` and ``c = sqrt(EA/P^L) K(S) L``; for the taut model
  ``p = 1`` and ``c = lambda``.  The buoy's tangential resonance is the
  mass ``z_1 eps`` on the unit spring of ``y``: ``eta^2 = 1/(eps z_1)``.

:class:`EquilibriumReference` is an independent DOP853 solution of the
equilibrium (15)-(16), the source of ``p`` and ``c`` for the variable-tension
reference.

Elements are Lagrange elements of any order on Gauss-Lobatto nodes (order 2
is the quadratic element; the default order 6 converges so fast that no
extrapolation is needed, :func:`richardson` is there for low orders), with
Gauss-Legendre quadrature, X(0) = 0 at the anchor, and dense generalised
eigenproblems solved by ``scipy.linalg.eigh``.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

DEFAULT_ORDER = 6


@lru_cache(maxsize=None)
def _reference_element(order: int, quadrature_points: int):
    """Shape functions and derivatives of the order-p Lagrange element on [-1, 1]."""
    # Gauss-Lobatto nodes: -1, 1 and the roots of P_p'.
    legendre = np.polynomial.legendre.Legendre.basis(order)
    interior = np.sort(legendre.deriv().roots().real) if order > 1 else np.array([])
    nodes = np.concatenate([[-1.0], interior, [1.0]])
    points, weights = np.polynomial.legendre.leggauss(quadrature_points)
    # Lagrange basis through the nodes, evaluated by the product formula.
    values = np.ones((quadrature_points, order + 1))
    slopes = np.zeros((quadrature_points, order + 1))
    for i in range(order + 1):
        others = [j for j in range(order + 1) if j != i]
        for j in others:
            values[:, i] *= (points - nodes[j]) / (nodes[i] - nodes[j])
        for m in others:
            term = np.full(quadrature_points, 1.0 / (nodes[i] - nodes[m]))
            for j in others:
                if j != m:
                    term *= (points - nodes[j]) / (nodes[i] - nodes[j])
            slopes[:, i] += term
    return nodes, points, weights, values, slopes


class StringMesh:
    """Assembled string matrices on [0, 1] with X(0) = 0 eliminated.

    ``stiffness = int p X'^2``, ``mass = int X^2`` and ``load = int c N_i`` (the
    stretching vector), for callables ``p(xi)`` and ``c(xi)`` (default 1).
    The last unknown is X(1).
    """

    def __init__(self, elements: int, order: int = DEFAULT_ORDER, tension=None,
                 coupling=None, quadrature_points: int | None = None):
        self.elements, self.order = elements, order
        quadrature_points = quadrature_points or order + 4
        nodes, points, weights, values, slopes = _reference_element(order, quadrature_points)
        size = elements * order + 1
        stiffness = np.zeros((size, size))
        mass = np.zeros((size, size))
        load = np.zeros(size)
        edges = np.linspace(0.0, 1.0, elements + 1)
        halves = 0.5 * np.diff(edges)
        xi = edges[:-1, None] + halves[:, None] * (points + 1.0)      # (elements, points)
        p = np.ones_like(xi) if tension is None else np.asarray(tension(xi.ravel()),
                                                                float).reshape(xi.shape)
        c = np.ones_like(xi) if coupling is None else np.asarray(coupling(xi.ravel()),
                                                                 float).reshape(xi.shape)
        coordinates = np.zeros(size)
        for e in range(elements):
            half = halves[e]
            dofs = slice(e * order, e * order + order + 1)
            derivative = slopes / half
            stiffness[dofs, dofs] += derivative.T @ ((weights * half * p[e])[:, None]
                                                     * derivative)
            mass[dofs, dofs] += values.T @ ((weights * half)[:, None] * values)
            load[dofs] += values.T @ (weights * half * c[e])
            coordinates[dofs] = edges[e] + half * (nodes + 1.0)
        self.stiffness = stiffness[1:, 1:]
        self.mass = mass[1:, 1:]
        self.load = load[1:]
        self.coordinates = coordinates[1:]


def _mesh_for(count: int, order: int, elements: int | None):
    """Elements enough to resolve eta up to (count + 2) pi: eta h <= 0.37 order.

    For order 6 that is eta h <= 2.2, about 17 nodes per wavelength, where the
    eigenvalue error is below 1e-9 (see the convergence test).
    """
    if elements is not None:
        return elements
    eta_max = (count + 2) * math.pi
    return max(8, int(math.ceil(eta_max / (0.37 * order))))


def _solve(stiffness, mass, count):
    """Lowest ``count`` eta; eigenvalues eta^2 < 1 from the inverse problem.

    ``eigh(K, M)`` has absolute errors of order 1e-16 times its largest
    eigenvalue, too much for the pendulum modes of a heavy buoy (eta ~ 1e-3);
    ``eigh(M, K)`` gives 1/eta^2 with errors relative to the largest 1/eta^2,
    i.e. the low modes to full relative precision.
    """
    values = eigh(stiffness, mass, eigvals_only=True, driver="gvd")[:count]
    low = int(np.count_nonzero(values < 1.0))
    if low:
        inverse = eigh(mass, stiffness, eigvals_only=True, driver="gvd")[::-1][:low]
        values[:low] = np.sort(1.0 / inverse)
    return np.sqrt(np.maximum(values, 0.0))


def out_of_plane_eta(mass_ratio: float, count: int, elements: int | None = None,
                     order: int = DEFAULT_ORDER, tension=None) -> np.ndarray:
    """Lowest ``count`` out-of-plane eta by FE (``mass_ratio = inf``: fixed at the buoy)."""
    mesh = StringMesh(_mesh_for(count, order, elements), order, tension)
    stiffness, mass = mesh.stiffness.copy(), mesh.mass.copy()
    if math.isinf(mass_ratio):
        stiffness, mass = stiffness[:-1, :-1], mass[:-1, :-1]
    else:
        mass[-1, -1] += mass_ratio
    return _solve(stiffness, mass, count)


def in_plane_system(lambda_squared: float, mass_ratio: float, strain: float, count: int,
                    elements: int | None = None, order: int = DEFAULT_ORDER, tension=None,
                    coupling=None):
    """Stiffness and mass matrices of the in-plane problem (unknowns X..., then y).

    ``coupling`` (a callable c(xi)) overrides ``lambda_squared`` (c = lambda).
    ``mass_ratio = 0`` condenses the massless y out (no stretching resistance);
    ``mass_ratio = inf`` clamps the buoy in both directions (X(1) = 0, y = 0).
    """
    mesh = StringMesh(_mesh_for(count, order, elements), order, tension, coupling)
    load = mesh.load if coupling is not None else math.sqrt(lambda_squared) * mesh.load
    n = mesh.stiffness.shape[0]
    if mass_ratio == 0:
        return mesh, mesh.stiffness.copy(), mesh.mass.copy()
    if math.isinf(mass_ratio):
        keep = slice(0, n - 1)
        stiffness = mesh.stiffness[keep, keep] + np.outer(load[keep], load[keep])
        return mesh, stiffness, mesh.mass[keep, keep].copy()
    stiffness = np.zeros((n + 1, n + 1))
    mass = np.zeros((n + 1, n + 1))
    stiffness[:n, :n] = mesh.stiffness + np.outer(load, load)
    stiffness[:n, n] = stiffness[n, :n] = -load
    stiffness[n, n] = 1.0
    mass[:n, :n] = mesh.mass
    mass[n - 1, n - 1] += mass_ratio
    mass[n, n] = mass_ratio * strain
    return mesh, stiffness, mass


def in_plane_eta(lambda_squared: float, mass_ratio: float, strain: float, count: int,
                 elements: int | None = None, order: int = DEFAULT_ORDER, tension=None,
                 coupling=None) -> np.ndarray:
    """Lowest ``count`` in-plane eta by FE."""
    _, stiffness, mass = in_plane_system(lambda_squared, mass_ratio, strain, count, elements,
                                         order, tension, coupling)
    return _solve(stiffness, mass, count)


def in_plane_modes(lambda_squared: float, mass_ratio: float, strain: float, count: int,
                   elements: int | None = None, order: int = DEFAULT_ORDER):
    """``(eta, xi, X)``: eta, node coordinates (xi > 0) and X at the nodes, one column a mode."""
    mesh, stiffness, mass = in_plane_system(lambda_squared, mass_ratio, strain, count,
                                            elements, order)
    values, vectors = eigh(stiffness, mass, driver="gvd")
    values, vectors = values[:count], vectors[:, :count]
    n = mesh.coordinates.size
    return np.sqrt(np.maximum(values, 0.0)), mesh.coordinates, vectors[:n]


def richardson(coarse: np.ndarray, fine: np.ndarray, refinement: float, rate: int) -> np.ndarray:
    """Richardson extrapolation of a quantity converging as h^rate."""
    factor = refinement**rate
    return (factor * fine - coarse) / (factor - 1.0)


class EquilibriumReference:
    """Independent equilibrium of eqs (15)-(16) by DOP853 (rtol 1e-12), buoy to anchor.

    Written from the force balance of a cable element: dP/dS = m_e g sin(theta),
    P dtheta/dS = m_e g cos(theta) + q sin(theta)|sin(theta)| with q = rho_f C_D D V^2/2
    (normal drag q sin^2(theta) on (sin, -cos)), and the stretched shape
    d(x, z)/dS = (1 + P/EA)(cos, sin).  Only the raw inputs of ``system`` are read.
    """

    def __init__(self, system, speed: float):
        rho, g = system.water_density, system.gravity
        area = math.pi / 4 * system.cable.diameter**2
        self.weight = (system.cable.density - rho) * area * g                # m_e g
        self.q = 0.5 * rho * system.cable.normal_drag_coefficient * system.cable.diameter \
            * speed**2
        self.buoy_drag = 0.5 * rho * system.buoy.drag_coefficient \
            * math.pi / 4 * system.buoy.diameter**2 * speed**2                  # H
        volume = system.buoy.volume or math.pi / 6 * system.buoy.diameter**3
        self.net_buoyancy = (rho * volume - system.buoy.mass) * g             # B - W
        self.length = system.cable.length
        self.stiffness = system.cable.axial_stiffness
        virtual_mass = (system.cable.density + system.cable.added_mass_coefficient * rho) * area
        buoy_mass = system.buoy.mass + system.buoy.added_mass_coefficient * rho * volume
        self.mass_ratio = buoy_mass / (virtual_mass * self.length)          # z_1 = M'/(m' L)
        weight, q, stiffness = self.weight, self.q, self.stiffness

        def rhs(_, y):
            tension, angle = y[0], y[1]
            sin, cos = math.sin(angle), math.cos(angle)
            stretch = 1 + tension / stiffness
            return [weight * sin, (weight * cos + q * sin * abs(sin)) / tension,
                    stretch * cos, stretch * sin]

        top = [math.hypot(self.net_buoyancy, self.buoy_drag),
               math.atan2(self.net_buoyancy, self.buoy_drag), 0.0, 0.0]
        self.solution = solve_ivp(rhs, [self.length, 0.0], top, method="DOP853", rtol=1e-12,
                                  atol=1e-12, dense_output=True)
        assert self.solution.success

    def tension(self, arc):
        return self.solution.sol(arc)[0]

    def angle(self, arc):
        return self.solution.sol(arc)[1]

    def curvature(self, arc):
        tension, angle = self.solution.sol(arc)[:2]
        return (self.weight * np.cos(angle) + self.q * np.sin(angle) * np.abs(np.sin(angle))) \
            / tension

    def position(self, arc):
        """(x, z) relative to the anchor."""
        states = self.solution.sol(np.asarray(arc))
        anchor = self.solution.sol(0.0)
        return states[2] - anchor[2], states[3] - anchor[3]

    @property
    def tension_at_buoy(self):
        return float(self.tension(self.length))

    def coefficients(self):
        """``(p, c, z1, eps)`` of the in-plane FE: p = P/P^L, c = sqrt(EA/P^L) K L."""
        top = self.tension_at_buoy
        scale = math.sqrt(self.stiffness / top) * self.length

        def p(xi):
            return self.tension(np.asarray(xi) * self.length) / top

        def c(xi):
            return scale * self.curvature(np.asarray(xi) * self.length)

        return p, c, self.mass_ratio, top / self.stiffness
