"""Full model: the 3-D linearisation of the cable–buoy system about its numerical equilibrium.

The taut and variable_tension models keep the small-curvature reduction of
eqs (1)–(7) and no drag.  This model linearises the geometrically exact
equations of an extensible string with a buoy at its end about the
equilibrium of :func:`.equilibrium.solve_equilibrium`, in three dimensions:

* unknowns: the displacement ``u(S)`` of the cable (``S`` the unstretched arc
  length, ``u(0) = 0`` at the anchor) and ``u(L)``, that of the buoy;
* internal force ``T t`` with ``T = EA (|r'| - 1)``: linearised,
  ``delta(T t) = EA (t.u') t + P/(1 + eps) (I - t t) u'`` (axial stiffness
  along the tangent, geometric stiffness across it, ``eps = P/EA``);
* inertia: ``m`` along the tangent, ``m + rho_f C_ac A`` across it (normal
  added mass only, as eqs (1)–(3)); the buoy ``M' = M + C_aB rho_f V_B`` in
  every direction;
* weight, buoyancy and net buoyancy of the buoy are constant forces (per
  unstretched length on the cable) and drop out, except through the
  equilibrium;
* the cable's quasi-steady normal drag ``f = 1/2 rho_f C_D D |v_n| v_n`` with
  ``v_n = (I - t t)(U - du/dt)`` (eqs 10–11 without the tangential drag of
  eq 9), per unstretched length exactly as in ``solve_equilibrium`` (MoorDyn
  does the same: its node drag is ``1/4 rho C_dn d (l_i + l_{i-1}) |v_p| v_p``
  with ``l`` the unstretched segment lengths), so that the equilibrium is an
  exact equilibrium of these equations.  Linearised, it has a part in the
  rotation of the tangent ``delta t = (I - t t) u' / (1 + eps)``: the drag
  stiffness ``f = B u'`` with
  ``B = -A_d [(t.U) I + t U^T] (I - t t) / (1 + eps)`` and
  ``A_d = 1/2 rho_f C_D D (|v| I + v v^T / |v|)``, ``v = (I - t t) U``,
  non-symmetric and kept in the natural frequencies; and a part in the
  velocity, the damping ``-A_d (I - t t) du/dt``;
* the buoy's drag ``1/2 rho_f C_DB A_B |U - v| (U - v)``: damping
  ``1/2 rho_f C_DB A_B (|U| I + U U^T / |U|)`` only (a uniform current, so
  no dependence on position).

Symmetry.  The equilibrium lies in the vertical plane of the current and the
system is symmetric under reflection through that plane, so every
coefficient matrix above (3 x 3 at each S, in the frame x downstream, y
across, z up) has zero x-y and y-z entries: the linearised operator
decouples exactly into an in-plane block (x and z, i.e. tangential and
normal in the plane, buoy x and z) and an out-of-plane block (y).  Modes are
classified by the block they come from (``test_physics_full.py`` assembles
the 3-D operator and checks that the coupling entries are zero).

Discretisation.  Galerkin in a single spectral element over the cable: the
linear function ``S / L`` (whose coefficient is the buoy displacement) and
the integrated Legendre polynomials ``(P_{k+1} - P_{k-1})(x)``, ``x = 2S/L - 1``,
which vanish at both ends and have orthonormal derivatives, per displacement
component; Gauss–Legendre quadrature of the coefficients.  The equilibrium
coefficients are analytic in S, so the eigenvalues converge exponentially
(a lumped-mass chain converges as h^2: 50 segments are 0.27 % off at mode 5;
here the default 33 functions per component hold the lowest 10 modes of each
family to 2e-7 and the lowest 16 to 4e-7 from 0 to 2 m/s and buoy masses of
0-200 kg), at about 5 ms for both families with damping.
Between the RK4 nodes of the equilibrium, P and theta are cubic Hermite
interpolants with the exact slopes of eqs (15)–(16), as in variable_tension
(their error is below 1e-8 of the frequencies: test).  A geometrically exact
lumped-mass chain (test) converges to this model as h^2 (Richardson over
200/400 segments: 5e-8), and with 50 segments it reproduces MoorDyn's free
decays (MoorDyn's discretisation), which are therefore 0.27 % below this
model at mode 5.

Eigenproblems.  Undamped: ``K phi = omega^2 M phi`` with the non-symmetric K
(geometric and axial stiffness plus drag stiffness), solved in full by the
QR algorithm after a Cholesky reduction of M, inverted: as the flexibility
``F^T K^-1 F`` (``M = F F^T``, eigenvalues ``1 / lambda``).  QR's error is
rounding of the largest eigenvalue; in K that is an axial mode, ``EA / P ~ 1e4``
times the tension's scale, which left the lowest in-plane frequencies with a
rounding noise of 1e-9..1e-8 from one speed to the next; in the flexibility the
largest are the lowest modes, whose noise is now about 1e-12 (test), at the
same cost (one LU of K).  Eigenvalues come out real up
to rounding for every case tested; ``omega`` is the real part of
``sqrt(lambda)`` and ``imaginary_ratio`` keeps ``|Im lambda| / |lambda|`` of
each mode: a ratio that is not tiny means the non-conservative drag
stiffness made two modes coalesce (a flutter-type pair, each reported with
the real part of its frequency).  Damped: the quadratic eigenproblem
``M s^2 + C s + K = 0`` projected (Petrov–Galerkin with the left and right
eigenvectors) on the lowest ``DAMPING_BASIS`` x count undamped modes of the
family (20 for 16: damping ratios within 7e-4 of the unprojected problem in
plane at 2 m/s, 2e-6 out of plane; the drag damping is strong, up to
``zeta ~ 4`` for the lowest modes at 2 m/s); each of the reported undamped
modes is matched to one damped root by the share of that mode in the root's
modal coordinates (a modal assurance criterion; the assignment of
``scipy.optimize.linear_sum_assignment``).  The damping ratio is
``-Re s / |s|`` for an oscillating root and, for a real root (an overdamped
mode), the ratio of the one-degree-of-freedom oscillator
``s^2 + 2 zeta omega s + omega^2 = 0`` with the undamped omega, which is
``>= 1``; a root with ``Re s >= 0`` (which positive semi-definite drag
damping and a stable stiffness exclude) would give NaN.
The frequencies reported are the undamped ones in every case.  Near
critical damping a mode's damped roots mix several undamped modes (a real
pair and complex roots of similar MAC), so which root it is matched to, and
the ratio, is ill-defined there (around 1 +- 0.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.linalg import eig, lu_factor, lu_solve, solve_triangular
from scipy.optimize import linear_sum_assignment

from .equilibrium import Equilibrium
from .parameters import SystemParameters

__all__ = [
    "FAMILIES",
    "FULL_MODE_COUNT",
    "SHAPE_POINTS",
    "FullModes",
    "shape_arc_length",
    "full_modes",
    "damped_roots",
    "default_resolution",
    "linearised_matrices",
    "modal_assurance",
    "match_modes",
    "track_modes",
]

FAMILIES = ("in_plane", "out_of_plane")

FULL_MODE_COUNT = 16
"""Modes of each family the full model reports by default (converged: see default_resolution)."""

SHAPE_POINTS = 16
"""Mode shapes are sampled at S = L k / SHAPE_POINTS, k = 1..SHAPE_POINTS (the buoy last)."""

DAMPING_BASIS = 1.25
"""The damped problem is projected on this many times the reported number of undamped modes."""

_COMPONENTS = {"in_plane": (0, 2), "out_of_plane": (1,), "3d": (0, 1, 2)}


def default_resolution(mode_count: int) -> int:
    """Basis functions per displacement component for ``mode_count`` converged modes.

    ``1.65 n + 6``: the smallest resolution that holds all n modes of both
    families within 1e-5 of a much finer one is 2.25 n at n = 8 and 1.73 n at
    n = 60 (Table 1, 0 and 2 m/s); see also the convergence table of
    ``test_physics_full.py`` (n = 16: 33, the lowest 16 within 4e-7 and the
    lowest 10 within 2e-7 from 0 to 2 m/s and buoy masses 0-200 kg).
    """
    return int(math.ceil(1.65 * mode_count)) + 6


@dataclass(frozen=True)
class FullModes:
    """Natural frequencies, damping ratios and mode shapes of the full model at one equilibrium.

    Per family (``in_plane``, ``out_of_plane``), ascending in frequency.

    Attributes
    ----------
    in_plane_hz, out_of_plane_hz : ndarray
        Undamped natural frequencies [Hz], drag stiffness included: what a
        free decay shows once the damping is removed.
    in_plane_damping_ratio, out_of_plane_damping_ratio : ndarray
        Modal damping ratio of each mode from the linearised drag (cable and
        buoy); ``>= 1`` for an overdamped mode (its frequency is still the
        undamped one).  Zero without a current (quadratic drag has no linear
        part at rest).
    in_plane_shapes : ndarray, (modes, 2 * SHAPE_POINTS)
        Tangential then normal displacement at the S of :func:`shape_arc_length`,
        unit Euclidean norm, the largest entry positive.
    out_of_plane_shapes : ndarray, (modes, SHAPE_POINTS)
        Displacement across the plane, normalised likewise.
    in_plane_imaginary_ratio, out_of_plane_imaginary_ratio : ndarray
        ``|Im lambda| / |lambda|`` of each eigenvalue lambda = omega^2 (see
        the module notes).
    resolution : int
        Basis functions per displacement component.
    """

    in_plane_hz: np.ndarray
    out_of_plane_hz: np.ndarray
    in_plane_damping_ratio: np.ndarray
    out_of_plane_damping_ratio: np.ndarray
    in_plane_shapes: np.ndarray
    out_of_plane_shapes: np.ndarray
    in_plane_imaginary_ratio: np.ndarray
    out_of_plane_imaginary_ratio: np.ndarray
    resolution: int

    def hz(self, family: str) -> np.ndarray:
        """Frequencies of ``family`` ('in_plane' or 'out_of_plane') [Hz]."""
        return getattr(self, f"{family}_hz")

    def damping_ratio(self, family: str) -> np.ndarray:
        """Damping ratios of ``family``."""
        return getattr(self, f"{family}_damping_ratio")

    def shapes(self, family: str) -> np.ndarray:
        """Sampled, normalised mode shapes of ``family`` (one row per mode)."""
        return getattr(self, f"{family}_shapes")


def shape_arc_length(length: float) -> np.ndarray:
    """Arc lengths at which the mode shapes are sampled [m]."""
    return length * np.arange(1, SHAPE_POINTS + 1) / SHAPE_POINTS


# ------------------------------------------------------------------ basis
@lru_cache(maxsize=32)
def _basis(resolution: int, points: int):
    """Basis values and x-derivatives at Gauss points on [-1, 1], and the weights.

    Column 0 is (1 + x)/2 (the buoy's function), columns k = 1..n-1 the
    integrated Legendre bubbles (P_{k+1} - P_{k-1}) / sqrt(2 (2k + 1)).
    """
    x, weights = np.polynomial.legendre.leggauss(points)
    values, slopes = _basis_at(resolution, x)
    for array in (x, weights, values, slopes):
        array.flags.writeable = False
    return x, weights, values, slopes


def _basis_at(resolution: int, x):
    x = np.asarray(x, float)
    legendre = np.polynomial.legendre.legvander(x, resolution)      # P_0 .. P_n
    k = np.arange(1, resolution)
    scale = 1.0 / np.sqrt(2.0 * (2 * k + 1))
    values = np.empty(x.shape + (resolution,))
    slopes = np.empty(x.shape + (resolution,))
    values[..., 0] = 0.5 * (1.0 + x)
    slopes[..., 0] = 0.5
    values[..., 1:] = (legendre[..., 2:resolution + 1] - legendre[..., :resolution - 1]) * scale
    slopes[..., 1:] = legendre[..., 1:resolution] * ((2 * k + 1) * scale)
    return values, slopes


@lru_cache(maxsize=32)
def _shape_basis(resolution: int):
    values, _ = _basis_at(resolution, 2.0 * np.arange(1, SHAPE_POINTS + 1) / SHAPE_POINTS - 1.0)
    values.flags.writeable = False
    return values


def _quadrature_points(resolution: int) -> int:
    return resolution + 24


# ------------------------------------------------------------------ coefficients
def _equilibrium_at(system: SystemParameters, equilibrium: Equilibrium, arc_length):
    """P and theta at ``arc_length``: cubic Hermite with the slopes of eqs (15)-(16)."""
    weight = system.cable_wet_weight_per_length
    angle = equilibrium.angle
    spline = CubicHermiteSpline(equilibrium.arc_length,
                                np.stack([equilibrium.tension, angle], axis=-1),
                                np.stack([weight * np.sin(angle), equilibrium.curvature],
                                         axis=-1))
    values = spline(arc_length)
    return values[..., 0], values[..., 1]


def _coefficients(system: SystemParameters, speed: float, tension, angle,
                  stretched_geometric_stiffness: bool = True):
    """3 x 3 coefficient fields (points, 3, 3): mass, stiffness D, drag stiffness B, damping.

    Frame: x downstream, y across, z up.  See the module notes for the formulas.
    """
    stiffness = system.cable.axial_stiffness
    area = system.cable_area
    tangent = np.zeros(np.shape(tension) + (3,))
    tangent[..., 0] = np.cos(angle)
    tangent[..., 2] = np.sin(angle)
    tt = tangent[..., :, None] * tangent[..., None, :]
    identity = np.eye(3)
    across = identity - tt
    stretch = 1.0 + tension / stiffness
    mass = system.cable_mass_per_length * identity \
        + (system.cable.added_mass_coefficient * system.water_density * area) * across
    geometric = tension / stretch if stretched_geometric_stiffness else tension
    elastic = stiffness * tt + geometric[..., None, None] * across
    current = np.array([speed, 0.0, 0.0])
    drag = 0.5 * system.water_density * system.cable.normal_drag_coefficient \
        * system.cable.diameter
    along = tangent @ current                                                 # t.U
    normal_flow = current - along[..., None] * tangent                        # v = (I - tt) U
    flow = np.linalg.norm(normal_flow, axis=-1)
    safe = np.where(flow > 0.0, flow, 1.0)
    jacobian = drag * (flow[..., None, None] * identity
                       + normal_flow[..., :, None] * normal_flow[..., None, :]
                       / safe[..., None, None])                               # A_d
    rotation = along[..., None, None] * identity + tangent[..., :, None] * current[None, :]
    drag_stiffness = -(jacobian @ rotation @ across) / stretch[..., None, None]
    damping = jacobian @ across
    return mass, elastic, drag_stiffness, damping


def _buoy_matrices(system: SystemParameters, speed: float):
    mass = system.buoy_virtual_mass * np.eye(3)
    current = np.array([speed, 0.0, 0.0])
    drag = 0.5 * system.water_density * system.buoy.drag_coefficient * system.buoy_frontal_area
    damping = drag * (abs(speed) * np.eye(3) + (np.outer(current, current) / abs(speed)
                                                if speed else 0.0))
    return mass, damping


class _Fields:
    """Coefficient fields at the quadrature points and the equilibrium angle at the shape
    points: what both families are assembled from."""

    def __init__(self, system, equilibrium, resolution, stretched_geometric_stiffness=True):
        length = system.cable.length
        self.resolution = resolution
        self.speed = float(equilibrium.speed)
        x, weights, self.values, slopes = _basis(resolution, _quadrature_points(resolution))
        points = np.concatenate([0.5 * length * (x + 1.0), shape_arc_length(length)])
        tension, angle = _equilibrium_at(system, equilibrium, points)
        quadrature = slice(0, len(x))
        self.shape_angle = angle[len(x):]
        self.mass, self.elastic, self.drag_stiffness, self.damping = _coefficients(
            system, self.speed, tension[quadrature], angle[quadrature],
            stretched_geometric_stiffness)
        jacobian = 0.5 * length                                     # dS/dx
        self.gradients = slopes / jacobian                          # d phi / dS
        self.weights = weights * jacobian
        self.buoy_mass, self.buoy_damping = _buoy_matrices(system, self.speed)

    def assemble(self, family):
        components = _COMPONENTS[family]
        resolution, values, gradients, w = (self.resolution, self.values, self.gradients,
                                            self.weights)
        size = len(components) * resolution
        mass, stiffness, damping = (np.empty((size, size)) for _ in range(3))
        for a, i in enumerate(components):
            rows = slice(a * resolution, (a + 1) * resolution)
            for b, j in enumerate(components):
                columns = slice(b * resolution, (b + 1) * resolution)
                mass[rows, columns] = values.T @ ((w * self.mass[:, i, j])[:, None] * values)
                stiffness[rows, columns] = \
                    gradients.T @ ((w * self.elastic[:, i, j])[:, None] * gradients) \
                    - values.T @ ((w * self.drag_stiffness[:, i, j])[:, None] * gradients)
                damping[rows, columns] = values.T @ ((w * self.damping[:, i, j])[:, None]
                                                     * values)
                mass[a * resolution, b * resolution] += self.buoy_mass[i, j]
                damping[a * resolution, b * resolution] += self.buoy_damping[i, j]
        return mass, stiffness, damping


def linearised_matrices(system: SystemParameters, equilibrium: Equilibrium,
                        resolution: int | None = None, family: str = "3d",
                        stretched_geometric_stiffness: bool = True):
    """Mass, stiffness and damping matrices M, K, C of one block (or the 3-D operator).

    ``M u'' + C u' + K u = 0``; DOFs ordered component by component
    (x, y, z of ``family``'s components), each with the buoy's function first
    and then the bubbles.  ``family`` is ``'in_plane'`` (x, z),
    ``'out_of_plane'`` (y) or ``'3d'`` (x, y, z, for the symmetry check).
    ``stretched_geometric_stiffness=False`` uses P instead of P/(1 + eps)
    across the tangent, the small-strain string of eqs (22)-(28) (for the
    comparison with variable_tension at V = 0 only).
    """
    resolution = resolution or default_resolution(FULL_MODE_COUNT)
    return _Fields(system, equilibrium, resolution, stretched_geometric_stiffness
                   ).assemble(family)


# ------------------------------------------------------------------ eigenproblems
def _family_modes(fields, family, count, damping_basis=None):
    """Frequencies [Hz], damping ratios, sampled shapes and imaginary ratios of one family."""
    resolution = fields.resolution
    mass, stiffness, damping = fields.assemble(family)
    factor = np.linalg.cholesky(mass)                                 # M = F F^T
    # The flexibility F^T K^-1 F has the eigenvectors of F^-1 K F^-T and the eigenvalues
    # 1 / lambda: its largest are the lowest modes, which QR then resolves to rounding of
    # themselves rather than of the axial modes' lambda (EA / P ~ 1e4 above them).
    flexibility = factor.T @ lu_solve(lu_factor(stiffness, check_finite=False), factor,
                                      check_finite=False)
    inverse_values, left, right = eig(flexibility, left=True, right=True,
                                      check_finite=False, overwrite_a=True)
    order = np.argsort(-inverse_values.real)
    values = 1.0 / inverse_values
    if damping_basis is None:
        damping_basis = _damping_basis(count)
    basis_count = min(len(order), max(count, damping_basis))
    order = order[:basis_count]
    values, left, right = values[order], left[:, order], right[:, order]
    imaginary_ratio = np.abs(values.imag) / np.abs(values)
    if np.all(imaginary_ratio < 1e-10):
        # real eigenvalues have real eigenvectors (LAPACK returns them real)
        values, left, right = values.real, left.real, right.real
    # sign: the largest entry of each right vector positive; then w_k^T y_k = 1
    right = right / right[np.argmax(np.abs(right), axis=0), np.arange(basis_count)]
    left = left / np.sum(left.conj() * right, axis=0).conj()
    omega = np.sqrt(values.astype(complex)).real
    coefficients = solve_triangular(factor, right[:, :count], lower=True, trans="T")
    shapes = _sampled_shapes(family, coefficients.real, resolution, fields.shape_angle)
    ratios = _damping_ratios(factor, damping, left, right, values, omega, count)
    return omega[:count] / (2.0 * math.pi), ratios, shapes, imaginary_ratio[:count]


def _damping_basis(count: int) -> int:
    return int(math.ceil(DAMPING_BASIS * count))


def _damping_ratios(factor, damping, left, right, values, omega, count):
    """Damping ratio of the lowest ``count`` modes from the projected quadratic problem."""
    if not np.any(damping):
        return np.zeros(count)
    reduced = solve_triangular(factor, solve_triangular(factor, damping.T, lower=True).T,
                               lower=True)                            # F^-1 C F^-T
    modal = left.conj().T @ reduced @ right                           # W^H C~ Y
    size = len(values)
    companion = np.zeros((2 * size, 2 * size), modal.dtype)
    companion[:size, size:] = np.eye(size)
    companion[size:, :size] = -np.diag(values)
    companion[size:, size:] = -modal
    roots, vectors = eig(companion, check_finite=False, overwrite_a=True)
    keep = roots.imag >= -1e-12 * np.abs(roots)
    roots, vectors = roots[keep], vectors[:size, keep]
    # MAC in modal coordinates (the undamped modes are the unit vectors there)
    weights = np.abs(vectors[:count, :])**2 / np.sum(np.abs(vectors)**2, axis=0)
    rows, columns = linear_sum_assignment(-weights)
    ratios = np.full(count, np.nan)
    for row, column in zip(rows, columns):
        root, frequency = roots[column], omega[row]
        if abs(root.imag) > 1e-9 * abs(root):
            ratios[row] = -root.real / abs(root)
        elif root.real < 0.0:
            ratios[row] = max(1.0, -(root.real**2 + frequency**2) / (2.0 * frequency * root.real))
    return ratios


def _sampled_shapes(family, coefficients, resolution, angle):
    values = _shape_basis(resolution)                                 # (points, resolution)
    if family == "out_of_plane":
        shapes = (values @ coefficients).T
    else:
        x = (values @ coefficients[:resolution]).T
        z = (values @ coefficients[resolution:]).T
        cos, sin = np.cos(angle), np.sin(angle)
        shapes = np.concatenate([x * cos + z * sin, -x * sin + z * cos], axis=1)
    shapes = shapes / np.linalg.norm(shapes, axis=1, keepdims=True)
    largest = shapes[np.arange(len(shapes)), np.argmax(np.abs(shapes), axis=1)]
    return shapes * np.sign(largest)[:, None]


def full_modes(system: SystemParameters, equilibrium: Equilibrium,
               count: int = FULL_MODE_COUNT, resolution: int | None = None) -> FullModes:
    """Lowest ``count`` modes of each family of the full model at one equilibrium.

    Parameters
    ----------
    system : SystemParameters
    equilibrium : Equilibrium
        A single (not swept) equilibrium of ``solve_equilibrium``.
    count : int
        Modes per family.
    resolution : int, optional
        Basis functions per component, default ``default_resolution(count)``.
    """
    resolution = max(resolution or default_resolution(count), count + 2)
    fields = _Fields(system, equilibrium, resolution)
    results = {family: _family_modes(fields, family, count) for family in FAMILIES}
    fields = {}
    for family, (hz, ratios, shapes, imaginary) in results.items():
        fields[f"{family}_hz"] = hz
        fields[f"{family}_damping_ratio"] = ratios
        fields[f"{family}_shapes"] = shapes
        fields[f"{family}_imaginary_ratio"] = imaginary
    for value in fields.values():
        value.flags.writeable = False
    return FullModes(resolution=resolution, **fields)


def damped_roots(system: SystemParameters, equilibrium: Equilibrium, family: str,
                 resolution: int | None = None) -> np.ndarray:
    """Roots s of the whole (unprojected) quadratic problem ``M s^2 + C s + K = 0``.

    The free decay of the linearised system is a sum of ``exp(s t)`` over them: an
    oscillating root has frequency ``Im s / 2 pi`` [Hz], natural frequency
    ``|s| / 2 pi`` and damping ratio ``-Re s / |s|``; a real root is an overdamped
    (creeping) motion.  Roots with ``Im s >= 0``, by increasing ``|s|``; only the low
    ones are converged (those of the lowest ``FULL_MODE_COUNT`` modes at the default
    resolution).  Not part of an update (it costs a dense eigenproblem of twice the
    block's size): for comparisons with free decays.
    """
    resolution = resolution or default_resolution(FULL_MODE_COUNT)
    mass, stiffness, damping = _Fields(system, equilibrium, resolution).assemble(family)
    size = len(mass)
    companion = np.zeros((2 * size, 2 * size))
    companion[:size, size:] = np.eye(size)
    companion[size:, :size] = -np.linalg.solve(mass, stiffness)
    companion[size:, size:] = -np.linalg.solve(mass, damping)
    roots = eig(companion, right=False, check_finite=False, overwrite_a=True)
    roots = roots[roots.imag >= -1e-12 * np.abs(roots)]
    return roots[np.argsort(np.abs(roots))]


# ------------------------------------------------------------------ mode tracking
def modal_assurance(first, second) -> np.ndarray:
    """MAC matrix ``|a_i . b_j|^2 / (|a_i|^2 |b_j|^2)`` of two sets of shapes (rows)."""
    first, second = np.asarray(first, float), np.asarray(second, float)
    product = first @ second.T
    product *= product
    # squared norms as sums of squares: einsum's call costs more than both at these sizes
    product /= (first * first).sum(axis=1)[:, None]
    product /= (second * second).sum(axis=1)
    return product


def match_modes(previous_shapes, shapes) -> np.ndarray:
    """For each previous mode, the index of the current mode that is the same physical mode.

    The assignment that maximises the summed modal assurance criterion
    (``scipy.optimize.linear_sum_assignment``), one current mode per previous
    one; with more previous modes than current ones, the unmatched get -1.
    Through curve veering the shapes exchange with the frequencies, so the
    mode keeps its identity where its number changes.
    """
    rows, columns = _pairs(previous_shapes, shapes)
    matched = np.full(len(previous_shapes), -1, dtype=int)
    matched[rows] = columns
    return matched


def _pairs(previous_shapes, shapes) -> tuple[np.ndarray, np.ndarray]:
    """(previous, current) indices of the pairing of :func:`match_modes`, unpadded."""
    return linear_sum_assignment(modal_assurance(previous_shapes, shapes), maximize=True)


def track_modes(previous_ids, previous_shapes, shapes) -> np.ndarray:
    """Identity numbers of the modes ``shapes`` (rows, by frequency) after ``previous_shapes``.

    Each previous mode passes its number in ``previous_ids`` to the current mode
    :func:`match_modes` pairs it with; a current mode left unpaired (more modes than
    before) gets a number above all previous ones.  Start a sequence with
    ``numpy.arange(1, k + 1)``: the identity of a mode is then its number by
    frequency where it was first seen.
    """
    previous_ids = np.asarray(previous_ids, dtype=int)
    rows, columns = _pairs(previous_shapes, shapes)    # once per update and family
    ids = np.zeros(len(shapes), dtype=int)
    ids[columns] = previous_ids[rows]
    if len(columns) < len(ids):
        unpaired = np.flatnonzero(ids == 0)
        ids[unpaired] = previous_ids.max(initial=0) + 1 + np.arange(len(unpaired))
    return ids
