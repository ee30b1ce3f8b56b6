"""The full model (physics/full.py): 3-D linearisation about the numerical equilibrium.

Independent checks:

(1) V = 0: a vertical cable without curvature or drag, where the full model
    must reduce to variable_tension's string (an independent Ritz
    discretisation) and to the exact axial bar with an end mass;
(2) C_D = C_DB = 0 in a current: the vertical cable again;
(3) a deliberately simple, geometrically exact lumped-mass chain written
    here (finite-difference Jacobian of its nodal forces about its own
    Newton-solved equilibrium, Richardson-extrapolated over N = 200 and 400
    segments): the drag stiffness and every curvature term;
(4) damping: the same chain's quadratic eigenproblem;
(5) MoorDyn free decays (test/data/moordyn/moordyn_reference.json, when present).

Also: the reflection symmetry (exact block decoupling), convergence over the
resolution, the equilibrium grid, the switch to variable_tension above the
resolved modes, mode tracking by MAC, and the analysis hook.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sparse
from scipy.integrate import simpson
from scipy.linalg import eig
from scipy.sparse.linalg import eigs

from conftest import volume_for_weight_ratio, worst_differences
from cable_buoy_ros.physics import (AnalysisSettings, SystemParameters, analyze, modal_parameters,
                                    solve_equilibrium, variable_tension_eigenvalues)
from cable_buoy_ros.physics.full import (FULL_MODE_COUNT, SHAPE_POINTS, damped_roots,
                                         default_resolution, full_modes, linearised_matrices,
                                         track_modes,
                                         match_modes, modal_assurance)

TABLE1 = SystemParameters()
COUNT = 10
MOORDYN_DATA = Path(__file__).resolve().parent / "data" / "moordyn"
# Table 1 (buoys of 0, 50, 200 kg) and its 50 kg buoy on a buoyant and a neutral cable
MOORDYN_REFERENCES = ("moordyn_reference.json", "moordyn_buoyant_reference.json",
                      "moordyn_neutral_reference.json")

record, report_worst = worst_differences("test_physics_full: worst relative differences", 44)


def system_with_buoy(mass: float, weight_ratio: float = 5.0) -> SystemParameters:
    """Table 1 with buoy mass ``mass`` and the volume that gives R_w = ``weight_ratio``."""
    system = replace(TABLE1, buoy=replace(TABLE1.buoy, mass=mass))
    return replace(system, buoy=replace(system.buoy,
                                        volume=volume_for_weight_ratio(weight_ratio, system)))


def generalized_eigenvalues(mass, stiffness):
    values = eig(stiffness, mass, right=False)
    return np.sort(values.real)


# ----------------------------------------------------------- lumped-mass reference
class LumpedChain:
    """Geometrically exact chain of N segments, node 0 the anchor, node N the buoy.

    Segment tension EA (l/l0 - 1) along the chord; at each node half of each
    adjacent segment's mass, weight in water and normal drag
    ``1/2 rho C_D D l0 |v_n| v_n`` with the node tangent along the chord of
    its two neighbours (as MoorDyn), and the normal added mass; the buoy
    node adds M', the net buoyancy and its drag.  Everything per unstretched
    length, so it converges to the continuum of full.py as h^2.
    """

    def __init__(self, system, speed, segments):
        self.system = system
        self.segments = segments
        self.l0 = system.cable.length / segments
        self.lumped = np.full(segments, self.l0)
        self.lumped[-1] = 0.5 * self.l0
        self.current = np.array([speed, 0.0, 0.0])
        self.drag = 0.5 * system.water_density * system.cable.normal_drag_coefficient \
            * system.cable.diameter
        self.buoy_drag = 0.5 * system.water_density * system.buoy.drag_coefficient \
            * system.buoy_frontal_area
        equilibrium = solve_equilibrium(system, speed)
        arc = np.arange(1, segments + 1) * self.l0
        guess = np.column_stack([np.interp(arc, equilibrium.arc_length, equilibrium.horizontal),
                                 0.0 * arc,
                                 np.interp(arc, equilibrium.arc_length, equilibrium.vertical)])
        self.positions = self._newton(guess)

    def tangents(self, r):
        nodes = np.vstack([np.zeros((1, 3)), r])
        chord = np.vstack([nodes[2:], nodes[-1:]]) - np.vstack([nodes[:-2], nodes[-2:-1]])
        return chord / np.linalg.norm(chord, axis=1, keepdims=True)

    def forces(self, r, v):
        system = self.system
        d = np.diff(np.vstack([np.zeros((1, 3)), r]), axis=0)
        stretched = np.linalg.norm(d, axis=1)
        segment = (system.cable.axial_stiffness * (stretched / self.l0 - 1.0)
                   / stretched)[:, None] * d
        f = -segment
        f[:-1] += segment[1:]
        f[:, 2] -= system.cable_wet_weight_per_length * self.lumped
        t = self.tangents(r)
        w = self.current - v
        normal = w - np.sum(w * t, axis=1)[:, None] * t
        f += (self.drag * self.lumped * np.linalg.norm(normal, axis=1))[:, None] * normal
        f[-1, 2] += system.net_buoyancy
        relative = self.current - v[-1]
        f[-1] += self.buoy_drag * np.linalg.norm(relative) * relative
        return f

    def jacobian(self, r, v, velocity, components, step=1e-7):
        """Central-difference d(force)/d(position or velocity), DOFs node by node."""
        size = len(components) * self.segments
        jacobian = np.empty((size, size))
        column = 0
        for node in range(self.segments):
            for component in components:
                delta = np.zeros_like(r)
                delta[node, component] = step
                if velocity:
                    change = self.forces(r, v + delta) - self.forces(r, v - delta)
                else:
                    change = self.forces(r + delta, v) - self.forces(r - delta, v)
                jacobian[:, column] = (change[:, list(components)] / (2 * step)).ravel()
                column += 1
        return jacobian

    def _newton(self, r):
        zero = np.zeros_like(r)
        for _ in range(40):
            step = np.linalg.solve(self.jacobian(r, zero, False, (0, 2)),
                                   -self.forces(r, zero)[:, [0, 2]].ravel())
            r[:, [0, 2]] += step.reshape(-1, 2)
            if np.max(np.abs(step)) < 1e-11:
                return r
        raise AssertionError("lumped equilibrium did not converge")

    def matrices(self, components):
        """Mass (sparse), stiffness and damping of the block with these components."""
        system = self.system
        r, zero = self.positions, np.zeros_like(self.positions)
        tangent = self.tangents(r)
        added = system.cable.added_mass_coefficient * system.water_density * system.cable_area
        blocks = []
        for node in range(self.segments):
            across = np.eye(3) - np.outer(tangent[node], tangent[node])
            block = self.lumped[node] * (system.cable_mass_per_length * np.eye(3)
                                         + added * across)
            if node == self.segments - 1:
                block = block + system.buoy_virtual_mass * np.eye(3)
            blocks.append(block[np.ix_(components, components)])
        mass = sparse.block_diag(blocks, format="csc")
        return (mass, -self.jacobian(r, zero, False, components),
                -self.jacobian(r, zero, True, components))

    def frequencies(self, components, count):
        mass, stiffness, _ = self.matrices(components)
        operator = sparse.csc_matrix(sparse.linalg.spsolve(mass, sparse.csc_matrix(stiffness)))
        values = eigs(operator, k=count + 4, sigma=0.0, return_eigenvectors=False)
        return np.sqrt(np.sort(values.real)[:count]) / (2 * math.pi)

    def damping(self, components, count):
        """Undamped omega, damped roots and the damping ratio matched to each mode (by MAC)."""
        mass, stiffness, damping = self.matrices(components)
        dense_mass = mass.toarray()
        a, b = np.linalg.solve(dense_mass, stiffness), np.linalg.solve(dense_mass, damping)
        size = len(a)
        values, vectors = eigs(sparse.csc_matrix(a), k=count + 6, sigma=0.0)
        order = np.argsort(values.real)[:count]
        omega, shapes = np.sqrt(values.real[order]), vectors[:, order].real
        companion = sparse.bmat([[None, sparse.identity(size)],
                                 [sparse.csc_matrix(-a), sparse.csc_matrix(-b)]], format="csc")
        roots, root_vectors = eigs(companion, k=6 * count, sigma=0.0)
        root_vectors = root_vectors[:size]
        norms = np.real(np.sum(root_vectors.conj() * (dense_mass @ root_vectors), axis=0))
        ratios = []
        for k in range(count):
            mac = np.abs(shapes[:, k] @ dense_mass @ root_vectors)**2 \
                / ((shapes[:, k] @ dense_mass @ shapes[:, k]) * norms)
            root = roots[np.argmax(mac)]
            if abs(root.imag) > 1e-9 * abs(root):
                ratios.append(-root.real / abs(root))
            else:
                ratios.append(-(root.real**2 + omega[k]**2) / (2 * omega[k] * root.real))
        return omega, roots, np.array(ratios)


def richardson(coarse, fine):
    """h^2 extrapolation from N and 2N segments."""
    return (4.0 * fine - coarse) / 3.0


# ----------------------------------------------------------- symmetry
@pytest.mark.parametrize("speed", (0.5, 2.0))
def test_reflection_symmetry_decouples_the_blocks_exactly(speed):
    eq = solve_equilibrium(TABLE1, speed)
    resolution = 24
    matrices = linearised_matrices(TABLE1, eq, resolution, family="3d")
    x, y, z = (slice(k * resolution, (k + 1) * resolution) for k in range(3))
    for matrix in matrices:
        scale = np.max(np.abs(matrix))
        for rows, columns in ((x, y), (y, x), (z, y), (y, z)):
            assert np.max(np.abs(matrix[rows, columns])) == 0.0
        assert np.max(np.abs(matrix[y, y])) > 1e-12 * scale
    # and the blocks are what full_modes solves
    in_plane = linearised_matrices(TABLE1, eq, resolution, family="in_plane")
    out_of_plane = linearised_matrices(TABLE1, eq, resolution, family="out_of_plane")
    plane = np.r_[np.arange(resolution), np.arange(2 * resolution, 3 * resolution)]
    for full, block, cross in zip(matrices, in_plane, out_of_plane):
        np.testing.assert_array_equal(full[np.ix_(plane, plane)], block)
        np.testing.assert_array_equal(full[y, y], cross)
    # the drag stiffness makes K non-symmetric in plane (it is kept, not symmetrised)
    stiffness = in_plane[1]
    assert np.max(np.abs(stiffness - stiffness.T)) > 1e-6 * np.max(np.abs(stiffness))


# ----------------------------------------------------------- convergence
CONVERGENCE_SPEEDS = (0.0, 0.5, 1.0, 2.0)
BUOY_MASSES = (0.0, 50.0, 200.0)


def test_default_resolution_is_converged():
    resolutions = (20, 24, 28, default_resolution(FULL_MODE_COUNT), 40, 48)
    reference_resolution = 64
    print(f"\nFull model: max relative change of the lowest {COUNT} (and {FULL_MODE_COUNT}) "
          f"modes against resolution {reference_resolution}, R_w = 5")
    print("  M [kg]  V [m/s]  res   in-plane 10   in-plane 16   out-of-plane 10   "
          "out-of-plane 16")
    worst = 0.0
    for mass in BUOY_MASSES:
        system = system_with_buoy(mass)
        for speed in CONVERGENCE_SPEEDS:
            eq = solve_equilibrium(system, speed)
            best = full_modes(system, eq, FULL_MODE_COUNT, resolution=reference_resolution)
            for resolution in resolutions:
                modes = full_modes(system, eq, FULL_MODE_COUNT, resolution=resolution)
                changes = [np.abs(modes.hz(family) / best.hz(family) - 1)
                           for family in ("in_plane", "out_of_plane")]
                marker = ""
                if resolution == default_resolution(FULL_MODE_COUNT):
                    marker = "  <- default"
                    worst = max(worst, *(c.max() for c in changes))
                    record("convergence, default resolution, 16 modes", max(c.max()
                                                                           for c in changes))
                print(f"  {mass:6.0f}  {speed:7.1f}  {resolution:3d}   "
                      f"{changes[0][:COUNT].max():.2e}      {changes[0].max():.2e}      "
                      f"{changes[1][:COUNT].max():.2e}          {changes[1].max():.2e}{marker}")
    # required: 0.05 % on the lowest 10; the default holds all 16 far tighter
    assert worst < 1e-6


def test_equilibrium_grid_does_not_limit_the_frequencies():
    for speed in (1.0, 2.0):
        default = full_modes(TABLE1, solve_equilibrium(TABLE1, speed))
        fine = full_modes(TABLE1, solve_equilibrium(TABLE1, speed, steps=256))
        for family in ("in_plane", "out_of_plane"):
            change = np.max(np.abs(default.hz(family) / fine.hz(family) - 1))
            record("equilibrium 32 vs 256 RK4 steps", change)
            assert change < 1e-7


# ----------------------------------------------------------- (1), (2) vertical cable
def axial_bar_with_end_mass(system, count=1):
    """Roots of k L tan(k L) = m L / M' (fixed-free bar with an end mass), as omega."""
    from scipy.optimize import brentq
    ratio = system.cable_mass_per_length * system.cable.length / system.buoy_virtual_mass
    roots = [brentq(lambda x: x * math.tan(x) - ratio, n * math.pi + 1e-12,
                    n * math.pi + math.pi / 2 - 1e-12) for n in range(count)]
    wave_speed = math.sqrt(system.cable.axial_stiffness / system.cable_mass_per_length)
    return np.array(roots) * wave_speed / system.cable.length


@pytest.mark.parametrize("mass", BUOY_MASSES)
def test_vertical_cable_reduces_to_variable_tension_and_the_axial_bar(mass):
    system = system_with_buoy(mass)
    eq = solve_equilibrium(system, 0.0)
    resolution = 48
    scale = float(modal_parameters(system, eq).frequency_scale)
    vt_in, vt_out = variable_tension_eigenvalues(system, eq, COUNT, basis_size=400)
    vt_in, vt_out = vt_in * scale, vt_out * scale
    # with P (not P/(1+eps)) across the tangent the string is variable_tension's exactly
    mass_matrix, stiffness, damping = linearised_matrices(system, eq, resolution, "out_of_plane",
                                                          stretched_geometric_stiffness=False)
    assert not np.any(damping)
    out_of_plane = np.sqrt(generalized_eigenvalues(mass_matrix, stiffness)[:COUNT]) / (2 * math.pi)
    difference = np.max(np.abs(out_of_plane / vt_out - 1))
    record("V = 0: full (P) vs variable_tension, out of plane", difference)
    assert difference < 2e-6
    mass_matrix, stiffness, _ = linearised_matrices(system, eq, resolution, "in_plane",
                                                    stretched_geometric_stiffness=False)
    omega = np.sqrt(generalized_eigenvalues(mass_matrix, stiffness)) / (2 * math.pi)
    axial = axial_bar_with_end_mass(system)[0] / (2 * math.pi)
    nearest = np.argmin(np.abs(omega - axial))
    record("V = 0: full axial mode vs exact bar + end mass",
           abs(omega[nearest] / axial - 1))
    assert abs(omega[nearest] / axial - 1) < 1e-9
    string = np.delete(omega, nearest)[:COUNT]
    difference = np.max(np.abs(string / vt_out - 1))
    record("V = 0: full (P) vs variable_tension, in plane", difference)
    assert difference < 2e-6
    # variable_tension's in-plane family is that string plus its quasi-static axial mode
    vt_axial = math.sqrt(system.cable.axial_stiffness
                         / (system.cable.length * system.buoy_virtual_mass)) / (2 * math.pi)
    with_axial = np.sort(np.r_[vt_out, vt_axial])[:COUNT]
    np.testing.assert_allclose(vt_in, with_axial, rtol=1e-8)
    # the exact geometric stiffness P/(1+eps) lowers each string mode by about eps/2
    modes = full_modes(system, eq)
    strain = eq.tension / system.cable.axial_stiffness
    shift = 1 - modes.out_of_plane_hz[:COUNT] / vt_out
    assert np.all(shift > 0.45 * strain.min()) and np.all(shift < 0.55 * strain.max())
    np.testing.assert_array_equal(modes.out_of_plane_damping_ratio, 0.0)
    np.testing.assert_array_equal(modes.in_plane_damping_ratio, 0.0)
    # cable tangential inertia (m L / 3 next to M'): the quasi-static axial mode is high by
    print(f"\nM = {mass:g} kg, V = 0: axial mode {axial:.4f} Hz (exact bar), variable_tension's "
          f"quasi-static {vt_axial:.4f} Hz ({vt_axial / axial - 1:+.2%}); string eps shift "
          f"{shift.min():.2e}..{shift.max():.2e}")


def test_no_drag_in_a_current_is_the_vertical_cable():
    system = replace(TABLE1, cable=replace(TABLE1.cable, normal_drag_coefficient=0.0),
                     buoy=replace(TABLE1.buoy, drag_coefficient=0.0))
    still = full_modes(system, solve_equilibrium(system, 0.0))
    current = full_modes(system, solve_equilibrium(system, 1.5))
    for family in ("in_plane", "out_of_plane"):
        np.testing.assert_allclose(current.hz(family), still.hz(family), rtol=1e-12)
        np.testing.assert_array_equal(current.damping_ratio(family), 0.0)
    # and that vertical cable is the Table 1 one at V = 0
    table1 = full_modes(TABLE1, solve_equilibrium(TABLE1, 0.0))
    np.testing.assert_allclose(still.out_of_plane_hz, table1.out_of_plane_hz, rtol=1e-12)


# ----------------------------------------------------------- (3) lumped-mass chain
@pytest.fixture(scope="module")
def chains():
    """Lumped chains of 200 and 400 segments at 1 and 2 m/s (Table 1)."""
    return {speed: {n: LumpedChain(TABLE1, speed, n) for n in (200, 400)}
            for speed in (1.0, 2.0)}


@pytest.mark.parametrize("speed", (1.0, 2.0))
def test_full_matches_the_lumped_mass_chain(speed, chains):
    modes = full_modes(TABLE1, solve_equilibrium(TABLE1, speed))
    print(f"\nV = {speed} m/s: full vs lumped chain (Richardson 200/400), lowest {COUNT}")
    for family, components in (("in_plane", (0, 2)), ("out_of_plane", (1,))):
        coarse, fine = (chains[speed][n].frequencies(components, COUNT) for n in (200, 400))
        extrapolated = richardson(coarse, fine)
        difference = np.abs(modes.hz(family)[:COUNT] / extrapolated - 1)
        raw = np.abs(modes.hz(family)[:COUNT] / fine - 1)
        record(f"lumped chain (Richardson) vs full, {family}", difference.max())
        print(f"  {family:13s} max {difference.max():.1e} (400 segments alone: {raw.max():.1e})")
        print("    full   ", np.array2string(modes.hz(family)[:COUNT], precision=6))
        print("    lumped ", np.array2string(extrapolated, precision=6))
        assert difference.max() < 1e-5
        # the chain itself is O(h^2): 400 segments leave ~2e-4 at mode 10
        assert raw.max() < 1e-3


def test_the_chain_decouples_too(chains):
    chain = chains[1.0][200]
    zero = np.zeros_like(chain.positions)
    jacobian = chain.jacobian(chain.positions, zero, False, (0, 1, 2))
    plane = np.r_[np.arange(0, jacobian.shape[0], 3), np.arange(2, jacobian.shape[0], 3)]
    across = np.arange(1, jacobian.shape[0], 3)
    assert np.max(np.abs(jacobian[np.ix_(plane, across)])) < 1e-8 * np.max(np.abs(jacobian))


# cables whose buoyancy is 5 and 0.76 times the buoy's net buoyancy (R_w = -0.20, -1.32),
# where the models differ most: (cable density [kg/m^3], diameter [m], buoy volume [m^3], V)
STRONGLY_BUOYANT = {"R_w -0.20 at 2 m/s": (300.0, 0.05, 0.06, 2.0),
                    "R_w -1.32 at 3 m/s": (900.0, 0.15, TABLE1.buoy.volume, 3.0)}


def buoyant_system(density: float, diameter: float, volume: float) -> SystemParameters:
    """Table 1 with this cable density and diameter [m] and buoy volume [m^3]."""
    return replace(TABLE1, cable=replace(TABLE1.cable, density=density, diameter=diameter),
                   buoy=replace(TABLE1.buoy, volume=volume))


@pytest.mark.parametrize("case", STRONGLY_BUOYANT)
def test_full_matches_the_lumped_chain_on_a_strongly_buoyant_cable(case):
    """The lowest 4 modes of both families within 1e-4 of the chain (Richardson 100/200
    segments), where taut and variable_tension put in-plane mode 1 at less than half (a
    seventeenth for taut at R_w -1.32: 0.0069 against 0.115 Hz)."""
    density, diameter, volume, speed = STRONGLY_BUOYANT[case]
    system = buoyant_system(density, diameter, volume)
    analyses = {model: analyze(system, speed, 0.0, AnalysisSettings(model=model, mode_count=4))
                for model in ("taut", "variable_tension", "full")}
    chain = {n: LumpedChain(system, speed, n) for n in (100, 200)}
    for family, components in (("in_plane", (0, 2)), ("out_of_plane", (1,))):
        extrapolated = richardson(*(chain[n].frequencies(components, 4) for n in (100, 200)))
        difference = getattr(analyses["full"], f"{family}_hz")[:4] / extrapolated - 1
        record(f"lumped chain (Richardson) vs full, strongly buoyant, {family}",
               np.max(np.abs(difference)))
        assert np.max(np.abs(difference)) < 1e-4
        if family == "in_plane":
            for model in ("taut", "variable_tension"):
                assert analyses[model].in_plane_hz[0] < 0.5 * extrapolated[0]


# ----------------------------------------------------------- (4) damping
@pytest.mark.parametrize("speed", (0.5, 1.0, 2.0))
def test_damping_matches_the_lumped_chain(speed):
    modes = full_modes(TABLE1, solve_equilibrium(TABLE1, speed))
    eq = solve_equilibrium(TABLE1, speed)
    print(f"\nV = {speed} m/s: damping ratios, full vs lumped chain (Richardson 100/200)")
    for family, components in (("in_plane", (0, 2)), ("out_of_plane", (1,))):
        coarse, fine = (LumpedChain(TABLE1, speed, n).damping(components, COUNT)
                        for n in (100, 200))
        lumped = richardson(coarse[2], fine[2])
        full = modes.damping_ratio(family)[:COUNT]
        print(f"  {family:13s} full   ", np.array2string(full, precision=4))
        print(f"  {'':13s} lumped ", np.array2string(lumped, precision=4))
        # damped roots: every root of the full model's (unprojected) quadratic problem in
        # the range of the lowest modes is a root of the chain's
        mass, stiffness, damping = linearised_matrices(TABLE1, eq, family=family)
        size = len(mass)
        inverse = np.linalg.inv(mass)
        companion = np.block([[np.zeros((size, size)), np.eye(size)],
                              [-inverse @ stiffness, -inverse @ damping]])
        roots = np.linalg.eigvals(companion)
        radius = 0.7 * fine[0][-1]
        chain_roots = fine[1]
        for root in roots[np.abs(roots) < radius]:
            nearest = np.min(np.abs(chain_roots - root)) / abs(root)
            record(f"damped roots, full vs 200-segment chain, {family}", nearest)
            assert nearest < 2e-3
        # damping ratios where the mode is clearly under- or overdamped in both
        clear = (np.abs(full - 1) > 0.15) & (np.abs(lumped - 1) > 0.15)
        assert clear.sum() >= COUNT - 2
        difference = np.abs(full[clear] / lumped[clear] - 1)
        record(f"damping ratio, full vs chain, {family}", difference.max())
        assert difference.max() < 2e-3
        assert np.all((full[clear] >= 1) == (lumped[clear] >= 1))
        if not clear.all():
            # near critical damping a mode's damped roots are a mixture of several
            # undamped modes (real pairs and complex roots of similar MAC): the matching
            # is ambiguous, in either code
            print(f"  {'':13s} near critical, not compared: modes "
                  f"{(np.flatnonzero(~clear) + 1).tolist()}")
    # the published damping is light only for the high modes at low speed
    assert np.all(modes.out_of_plane_damping_ratio > 0)


def chain_discriminant(speed: float, segments: int, mode: int) -> float:
    """``((s_1 - s_2) / 2)^2`` of the chain's two in-plane damped roots nearest ``-omega``
    of its undamped in-plane ``mode``: ``-Im^2`` while they are a complex pair, positive
    once they are two real roots, smooth through zero where they coalesce (the mode turns
    overdamped).  Dense eigenvalues: ARPACK does not converge at the double root."""
    mass, stiffness, damping = LumpedChain(TABLE1, speed, segments).matrices((0, 2))
    mass = mass.toarray()
    a, b = np.linalg.solve(mass, stiffness), np.linalg.solve(mass, damping)
    omega = math.sqrt(np.sort(np.linalg.eigvals(a).real)[mode - 1])
    size = len(a)
    roots = np.linalg.eigvals(np.block([[np.zeros((size, size)), np.eye(size)], [-a, -b]]))
    pair = roots[np.argsort(np.abs(roots + omega))[:2]]
    return float((0.25 * (pair[0] - pair[1])**2).real)


# (in-plane mode, a speed bracket where it turns overdamped) on Table 1
CRITICAL_BRACKETS = ((2, 0.28, 0.29), (1, 0.29, 0.30), (4, 0.92, 0.93))


def test_critical_damping_speeds_are_the_chains_coalescences():
    """Where a mode of the full model turns overdamped is where the lumped chain's pair of
    damped roots coalesces on the real axis (Richardson 50/100 segments, which agrees with
    100/200 to 1e-6 here): the full model's damping ratio of that mode crosses 1 within
    1e-5 of it, and the fast path splits its pieces there (its bisection on the direct
    computation; test_physics_speed_table).  The independent origin of the critical speeds
    that test uses.  (The other sliver it leaves to the direct computation there, in-plane
    mode 2 at 0.8305 m/s, is where the full model's matching exchanges that overdamped
    mode's two real roots: a choice of the matching with no counterpart in the chain's
    roots.)"""
    from scipy.optimize import brentq

    from cable_buoy_ros.physics.speed_table import _Piece, SpeedTable

    settings = AnalysisSettings(model="full")
    table = SpeedTable(TABLE1, settings)
    table.build([0.29, 0.92])
    splits = sorted({piece.origin for index in {table.base_index(0.29), table.base_index(0.92)}
                     for piece in table._built[index]
                     if isinstance(piece, _Piece) and piece.origin})
    for mode, low, high in CRITICAL_BRACKETS:
        coalescence = richardson(*(brentq(chain_discriminant, low, high, args=(n, mode),
                                          xtol=1e-8) for n in (50, 100)))
        ratios = [analyze(TABLE1, coalescence * (1 + step), 0.0, settings)
                  .in_plane_damping_ratio[mode - 1] for step in (-1e-5, 1e-5)]
        assert ratios[0] < 1.0 <= ratios[1], (mode, coalescence, ratios)
        split = min(splits, key=lambda origin: abs(origin - coalescence))
        record("critical speed, fast path's split vs chain's coalescence",
               abs(split / coalescence - 1))
        assert abs(split / coalescence - 1) < 1e-5, (mode, split, coalescence)


BUOYANT_DAMPING = {"MoorDyn's buoyant cable (R_w -123) at 2 m/s": (900.0, TABLE1.cable.diameter,
                                                                   TABLE1.buoy.volume, 2.0),
                   **STRONGLY_BUOYANT}


@pytest.mark.parametrize("case", BUOYANT_DAMPING)
def test_damping_on_a_buoyant_cable_is_the_chains(case):
    """Where the damping is far from proportional (zeta up to 5 in the lowest modes), which
    damped root an undamped mode is matched to is a choice (the chain's own MAC matching
    pairs some modes with a neighbour's root), so what is compared is free of it: the full
    model's damped roots in the range of the lowest modes are the chain's (Richardson
    100/200 segments: within 2e-4), and each published damping ratio is that of one of the
    chain's roots -- an oscillating root's ``-Re s / |s|``, or for an overdamped mode one of
    the real roots ``-omega (zeta +- sqrt(zeta^2 - 1))`` -- within the projection's error
    (DAMPING_BASIS: 2.8e-3 at the worst here)."""
    density, diameter, volume, speed = BUOYANT_DAMPING[case]
    system = buoyant_system(density, diameter, volume)
    eq = solve_equilibrium(system, speed)
    modes = full_modes(system, eq)
    for family, components in (("in_plane", (0, 2)), ("out_of_plane", (1,))):
        coarse, fine = (LumpedChain(system, speed, n).damping(components, COUNT)[1]
                        for n in (100, 200))
        chain_roots = np.array([richardson(coarse[np.argmin(np.abs(coarse - root))], root)
                                for root in fine])
        omega = 2 * math.pi * modes.hz(family)[:COUNT]
        roots = damped_roots(system, eq, family)
        for root in roots[np.abs(roots) < 0.7 * omega[-1]]:
            nearest = np.min(np.abs(chain_roots - root)) / abs(root)
            record(f"damped roots, full vs chain (Richardson), buoyant, {family}", nearest)
            assert nearest < 2e-4
        oscillating = chain_roots[np.abs(chain_roots.imag) > 1e-9 * np.abs(chain_roots)]
        for mode_omega, zeta in zip(omega, modes.damping_ratio(family)[:COUNT]):
            if zeta < 1.0:
                miss = np.min(np.abs(-oscillating.real / np.abs(oscillating) - zeta)) / zeta
            else:
                real_roots = -mode_omega * (zeta + np.array([1.0, -1.0]) * math.sqrt(zeta**2 - 1))
                miss = min(np.min(np.abs(chain_roots - root)) / abs(root) for root in real_roots)
            record(f"damping ratio as a chain root, buoyant, {family}", miss)
            assert miss < 5e-3


# ----------------------------------------------------------- undamped eigenvalues real
def test_eigenvalues_are_real_and_frequencies_ascend():
    for mass in BUOY_MASSES:
        system = system_with_buoy(mass)
        for speed in (0.5, 1.0, 2.0, 3.0):
            modes = full_modes(system, solve_equilibrium(system, speed))
            for family in ("in_plane", "out_of_plane"):
                assert np.all(np.diff(modes.hz(family)) > 0)
                assert np.max(getattr(modes, f"{family}_imaginary_ratio")) < 1e-10
                assert np.all(np.isfinite(modes.damping_ratio(family)))


@pytest.mark.parametrize("speed", (0.3, 1.0, 2.0))
def test_frequencies_follow_the_speed_to_rounding(speed):
    # A speed 1e-12 away moves every frequency by about 1e-12: the flexibility form keeps the
    # lowest in-plane modes at their own rounding (eig of F^-1 K F^-T left them 1e-9..6e-9
    # apart, the rounding of the axial modes, EA / P ~ 1e4 above them)
    for mass in (0.0, 50.0):
        system = system_with_buoy(mass)
        modes = [full_modes(system, solve_equilibrium(system, speed * (1.0 + step)))
                 for step in (0.0, 1e-12, 2e-12)]
        for family in ("in_plane", "out_of_plane"):
            for other in modes[1:]:
                assert np.max(np.abs(other.hz(family) / modes[0].hz(family) - 1.0)) < 2e-11
                assert np.max(np.abs(other.damping_ratio(family)
                                     - modes[0].damping_ratio(family))) < 1e-10


# ----------------------------------------------------------- shapes and tracking
def test_shapes_are_normalised_and_match_modes_tracks_them():
    eq = solve_equilibrium(TABLE1, 1.0)
    modes = full_modes(TABLE1, eq)
    assert modes.in_plane_shapes.shape == (FULL_MODE_COUNT, 2 * SHAPE_POINTS)
    assert modes.out_of_plane_shapes.shape == (FULL_MODE_COUNT, SHAPE_POINTS)
    for family in ("in_plane", "out_of_plane"):
        shapes = modes.shapes(family)
        np.testing.assert_allclose(np.linalg.norm(shapes, axis=1), 1.0, rtol=1e-12)
        mac = modal_assurance(shapes, shapes)
        np.testing.assert_allclose(np.diag(mac), 1.0, rtol=1e-12)
        permutation = np.random.default_rng(3).permutation(FULL_MODE_COUNT)
        np.testing.assert_array_equal(match_modes(shapes, shapes[permutation]),
                                      np.argsort(permutation))
        np.testing.assert_array_equal(match_modes(shapes, -shapes), np.arange(FULL_MODE_COUNT))
    # out-of-plane mode n changes sign n - 1 times along the cable and buoy (a string with
    # an end mass; mode 1 the pendulum)
    signs = np.sign(modes.out_of_plane_shapes[:6])
    assert [int(np.sum(np.diff(row) != 0)) for row in signs] == [0, 1, 2, 3, 4, 5]


def test_match_modes_through_the_veering_of_the_axial_mode():
    """In-plane modes 11 and 12 veer near 0.8 m/s (the buoy's axial mode and a string mode).

    In fine steps the shapes turn continuously along each frequency branch: every step
    matches mode k to mode k with MAC > 0.99.  Across the whole veering in one step the
    shapes have exchanged, and match_modes follows the physical mode to its new number.
    """
    identity = np.arange(12)
    speeds = np.linspace(0.7, 0.95, 126)
    shapes = [full_modes(TABLE1, solve_equilibrium(TABLE1, float(speed)), 12).in_plane_shapes
              for speed in speeds]
    for previous, current in zip(shapes, shapes[1:]):
        matched = match_modes(previous, current)
        np.testing.assert_array_equal(matched, identity)
        assert modal_assurance(previous, current)[identity, matched].min() > 0.99
    first, last = shapes[0], shapes[-1]
    matched = match_modes(first, last)
    np.testing.assert_array_equal(matched[:10], identity[:10])
    np.testing.assert_array_equal(matched[10:], [11, 10])
    assert modal_assurance(first, last)[11, 10] > 0.95
    # fewer current modes than previous ones: the unmatched get -1
    assert match_modes(first, last[:11])[11 if matched[11] >= 11 else 10] == -1
    # track_modes carries the identity numbers along: steps keep them, the jump swaps them
    ids = np.arange(1, 13)
    for previous, current in zip(shapes, shapes[1:]):
        ids = track_modes(ids, previous, current)
    np.testing.assert_array_equal(ids, np.arange(1, 13))
    np.testing.assert_array_equal(track_modes(np.arange(1, 13), first, last),
                                  list(range(1, 11)) + [12, 11])
    # a mode not seen before gets a new number
    np.testing.assert_array_equal(track_modes(np.arange(1, 11), first[:10], last[:12])[10:]
                                  .tolist(), [11, 12])


def test_track_modes_is_the_best_assignment_by_exhaustive_search():
    """track_modes against every pairing of 5 previous with 4, 5 or 6 current modes: each
    previous mode's number goes to the current mode of the pairing with the largest summed
    MAC (computed here from its definition); an unpaired current mode gets the next
    number."""
    rng = np.random.default_rng(11)
    for trial in range(300):
        previous = rng.normal(size=(5, 9))
        count = 4 + trial % 3
        # noisy copies of the previous shapes, reordered: from clear cases to near ties
        current = previous[np.r_[rng.permutation(5), rng.integers(5, size=1)][:count]]
        current = current + rng.uniform(0.1, 2.0) * rng.normal(size=current.shape)
        mac = np.array([[(a @ b) ** 2 / ((a @ a) * (b @ b)) for b in current]
                        for a in previous])
        pairs = max((list(zip(range(5), chosen)) if count >= 5 else
                     list(zip(chosen, range(count)))
                     for chosen in itertools.permutations(range(max(count, 5)), min(count, 5))),
                    key=lambda pairing: sum(mac[i, j] for i, j in pairing))
        previous_ids = rng.permutation(np.arange(1, 6) * 3)
        expected = np.zeros(count, dtype=int)
        for i, j in pairs:
            expected[j] = previous_ids[i]
        expected[expected == 0] = previous_ids.max() + 1 + np.arange(np.sum(expected == 0))
        np.testing.assert_array_equal(track_modes(previous_ids, previous, current), expected)


# ----------------------------------------------------------- the analysis hook
def test_analyze_full_publishes_the_full_model_and_screens_with_the_same_spectrum():
    settings = AnalysisSettings(model="full", mode_count=8)
    analysis = analyze(TABLE1, 1.0, 0.0, settings)
    modes = full_modes(TABLE1, analysis.equilibrium)
    np.testing.assert_array_equal(analysis.in_plane_hz, modes.in_plane_hz[:8])
    np.testing.assert_array_equal(analysis.out_of_plane_hz, modes.out_of_plane_hz[:8])
    np.testing.assert_array_equal(analysis.in_plane_damping_ratio,
                                  modes.in_plane_damping_ratio[:8])
    summary = analysis.to_dict()
    assert summary["model"] == "full"
    assert summary["in_plane_damping_ratio"] == modes.in_plane_damping_ratio[:8].tolist()
    json.dumps(summary, allow_nan=False)
    # the shapes of the published modes, for track_modes
    for family, shapes in zip(("in_plane", "out_of_plane"), analysis.mode_shapes):
        np.testing.assert_array_equal(shapes, modes.shapes(family)[:8])
    # taut and variable_tension have no drag: NaN, None in JSON
    for model in ("taut", "variable_tension"):
        other = analyze(TABLE1, 1.0, 0.0, AnalysisSettings(model=model, mode_count=8))
        assert other.mode_shapes is None
        assert np.all(np.isnan(other.in_plane_damping_ratio))
        assert len(other.out_of_plane_damping_ratio) == 8
        text = other.to_dict()
        assert text["in_plane_damping_ratio"] == [None] * 8
        json.dumps(text, allow_nan=False)


def test_modes_above_the_resolved_ones_come_from_variable_tension():
    count = FULL_MODE_COUNT + 8
    analysis = analyze(TABLE1, 1.0, 0.0, AnalysisSettings(model="full", mode_count=count))
    eq = analysis.equilibrium
    scale = analysis.modal.frequency_scale
    vt_in, vt_out = variable_tension_eigenvalues(TABLE1, eq, 120)
    np.testing.assert_array_equal(analysis.in_plane_hz[:FULL_MODE_COUNT],
                                  full_modes(TABLE1, eq).in_plane_hz)
    assert [len(shapes) for shapes in analysis.mode_shapes] == [FULL_MODE_COUNT] * 2
    # (variable_tension's basis follows the screen's mode count: 1e-9 between basis sizes)
    np.testing.assert_allclose(analysis.in_plane_hz[FULL_MODE_COUNT:],
                               vt_in[FULL_MODE_COUNT:count] * scale, rtol=1e-8)
    np.testing.assert_allclose(analysis.out_of_plane_hz[FULL_MODE_COUNT:],
                               vt_out[FULL_MODE_COUNT:count] * scale, rtol=1e-8)
    assert np.all(np.isnan(analysis.in_plane_damping_ratio[FULL_MODE_COUNT:]))
    assert np.all(np.isfinite(analysis.in_plane_damping_ratio[:FULL_MODE_COUNT]))
    assert np.all(np.diff(analysis.in_plane_hz) > 0)
    assert analysis.to_dict()["out_of_plane_damping_ratio"][-1] is None


def test_screen_uses_the_published_frequencies():
    """At a slow current every excitation falls among the published modes: the screen's
    nearest frequency is the published one, exactly."""
    count = FULL_MODE_COUNT + 4
    for speed in (0.02, 0.05, 0.08):
        analysis = analyze(TABLE1, speed, 0.0, AnalysisSettings(model="full", mode_count=count))
        published = {"in_plane": analysis.in_plane_hz, "out_of_plane": analysis.out_of_plane_hz}
        screened = 0
        for item in analysis.shedding:
            if item.nearest_mode <= count:
                assert item.nearest_hz == published[item.mode_family][item.nearest_mode - 1]
                screened += 1
        assert screened >= 2


@pytest.mark.parametrize("speed", (0.5, 1.0, 2.0))
def test_switch_to_variable_tension_is_smooth(speed):
    """Above the resolved modes full and variable_tension converge (string modes): quantified
    at the switch, modes FULL_MODE_COUNT and FULL_MODE_COUNT + 1."""
    eq = solve_equilibrium(TABLE1, speed)
    count = FULL_MODE_COUNT + 8
    modes = full_modes(TABLE1, eq, count)
    scale = float(modal_parameters(TABLE1, eq).frequency_scale)
    vt_in, vt_out = variable_tension_eigenvalues(TABLE1, eq, count)
    in_plane = modes.in_plane_hz / (vt_in * scale) - 1
    out_of_plane = modes.out_of_plane_hz / (vt_out * scale) - 1
    n = FULL_MODE_COUNT
    print(f"\nV = {speed} m/s: full / variable_tension - 1 by mode")
    print("  in plane     ", np.array2string(in_plane, precision=4, max_line_width=200))
    print("  out of plane ", np.array2string(out_of_plane, precision=4, max_line_width=200))
    switch = max(abs(in_plane[n - 1]), abs(in_plane[n]), abs(out_of_plane[n - 1]),
                 abs(out_of_plane[n]))
    record("full vs variable_tension at the switch (modes 16, 17)", switch)
    print(f"  at the switch (modes {n}, {n + 1}): {switch:.2e}")
    # far below the relative mode spacing (~1/n), so the joined spectrum stays ordered
    assert switch < 0.1 / n
    # mode 1 differs by more than ten times as much (13x at 0.5 m/s, 140x at 1 m/s, 310x
    # at 2 m/s): the reason for the full model
    assert max(abs(in_plane[0]), abs(out_of_plane[0])) > 10 * switch


def test_analyze_batch_full_is_analyze_one_by_one():
    from cable_buoy_ros.physics import analyze_batch
    settings = AnalysisSettings(model="full")
    east, north = [0.3, 1.0, 2.0], [0.0, 0.2, 0.0]
    for single, batched in zip((analyze(TABLE1, e, n, settings) for e, n in zip(east, north)),
                               analyze_batch(TABLE1, east, north, settings)):
        np.testing.assert_array_equal(single.in_plane_hz, batched.in_plane_hz)
        np.testing.assert_array_equal(single.out_of_plane_damping_ratio,
                                      batched.out_of_plane_damping_ratio)
        assert single.shedding == batched.shedding


def test_inextensible_buoy_position_is_shorter_by_the_stretch():
    analysis = analyze(TABLE1, 1.2, 0.5, AnalysisSettings(model="full"))
    stretched = np.asarray(analysis.buoy_position_enu)
    rigid = np.asarray(analysis.buoy_position_inextensible)
    eq = analysis.equilibrium
    # both are the integral of (cos theta, sin theta) along the cable, stretched by 1 + P/EA
    # or not: Simpson's rule on the equilibrium grid gives them within 1.4e-7 m (the stretch
    # moves the buoy by 12 mm)
    for position, stretch in ((stretched, 1.0 + eq.tension / TABLE1.cable.axial_stiffness),
                              (rigid, 1.0)):
        horizontal = simpson(stretch * np.cos(eq.angle), x=eq.arc_length)
        vertical = simpson(stretch * np.sin(eq.angle), x=eq.arc_length)
        assert abs(math.hypot(position[0], position[1]) - horizontal) < 1e-6
        assert abs(position[2] - vertical) < 1e-6
    assert np.linalg.norm(stretched - rigid) > 1e-2
    # same heading: the horizontal parts are parallel
    assert abs(stretched[0] * rigid[1] - stretched[1] * rigid[0]) < 1e-9
    assert analysis.to_dict()["equilibrium"]["buoy_position_inextensible"] == rigid.tolist()


# ----------------------------------------------------------- (5) MoorDyn
def moordyn_cases(name: str = "moordyn_reference.json") -> list[dict]:
    return json.loads((MOORDYN_DATA / name).read_text())["cases"]


def moordyn_system(case: dict) -> SystemParameters:
    """The system of a MoorDyn case: Table 1 with the case's buoy and cable density."""
    return replace(TABLE1, buoy=replace(TABLE1.buoy, mass=case["buoy_mass"],
                                        volume=case["buoy_volume"]),
                   cable=replace(TABLE1.cable,
                                 density=case.get("cable_density", TABLE1.cable.density)))


def identify_reference_modes(reference, chain_hz, tolerance=1e-3):
    """Mode number (1-based) of each reference frequency: the 50-segment chain's mode within
    ``tolerance`` (MoorDyn's discretisation: they agree to ~1e-6), or 0 where there is none
    (not a mode of the linearised system: an artefact of the free-decay extraction)."""
    numbers = []
    for value in reference:
        distance = np.abs(chain_hz / value - 1)
        nearest = int(np.argmin(distance))
        numbers.append(nearest + 1 if distance[nearest] < tolerance else 0)
    return np.array(numbers)


@pytest.mark.parametrize("reference_file", MOORDYN_REFERENCES)
def test_full_matches_moordyn_free_decays(reference_file):
    """Modes 1-5 of both families within 0.5 % of MoorDyn's free decays (50 segments).

    Each MoorDyn frequency is given the mode number of the 50-segment lumped chain of this
    file (MoorDyn's discretisation: node drag and added mass with the tangent of the
    neighbours' chord, unstretched lengths) within 0.1 %; a frequency with no chain mode
    that close is listed as an extraction artefact and not compared (at most one per
    family and case).  The table also compares taut and variable_tension at the same
    mode numbers.
    """
    cases = moordyn_cases(reference_file)
    assert cases
    rows, artefacts, worst = [], [], {}
    chains_50 = {}
    for case in cases:
        system = moordyn_system(case)
        speed = case["current_speed"]
        chains_50[case["buoy_mass"], speed] = LumpedChain(system, speed, 50)
        analyses = {model: analyze(system, speed, 0.0,
                                   AnalysisSettings(model=model, mode_count=8))
                    for model in ("taut", "variable_tension", "full")}
        for family in ("in_plane", "out_of_plane"):
            reference = np.asarray(case[f"{family}_hz"], float)[:5]
            chain = chains_50[case["buoy_mass"], speed].frequencies(
                (0, 2) if family == "in_plane" else (1,), 8)
            numbers = identify_reference_modes(reference, chain)
            for value in reference[numbers == 0]:
                artefacts.append((case["buoy_mass"], speed, family, value))
            assert len(set(numbers[numbers > 0])) == np.sum(numbers > 0)
            matched = numbers > 0
            assert matched.sum() >= 4
            results = {model: getattr(analysis, f"{family}_hz") for model, analysis
                       in analyses.items()}
            results["chain, 50 segments"] = chain
            for model, hz in results.items():
                difference = hz[numbers[matched] - 1] / reference[matched] - 1
                key = (model, family)
                worst[key] = max(worst.get(key, 0.0), float(np.max(np.abs(difference))))
                rows.append((case["buoy_mass"], speed, model, family, numbers[matched],
                             difference))
    print(f"\nvs MoorDyn, {reference_file} ({len(cases)} cases): relative difference "
          "by mode number")
    for mass, speed, model, family, numbers, difference in rows:
        print(f"  M {mass:5.0f}  V {speed:3.1f}  {model:18s} {family:13s} "
              + " ".join(f"{n}:{d:+.4f}" for n, d in zip(numbers, difference)))
    for mass, speed, family, value in artefacts:
        print(f"  not a mode of the linearised system: M {mass:g} V {speed:g} {family} "
              f"{value:.5f} Hz")
    print("worst |difference| per model and family:")
    for (model, family), value in sorted(worst.items()):
        print(f"  {model:18s} {family:13s} {value:.2e}")
        if model in ("full", "chain, 50 segments"):
            record(f"MoorDyn vs {model}, {family}", value)
    assert worst[("full", "in_plane")] < 5e-3
    assert worst[("full", "out_of_plane")] < 5e-3
    # what is left is MoorDyn's discretisation: the same 50-segment lumped chain reproduces it
    # (identification at 1e-3, agreement observed ~1e-6)
    assert worst[("chain, 50 segments", "in_plane")] < 1e-4
    assert worst[("chain, 50 segments", "out_of_plane")] < 1e-4
    # at most one stray frequency in a family's five
    assert all(sum(1 for a in artefacts if a[:3] == key[:3]) <= 1 for key in artefacts)


@pytest.mark.parametrize("reference_file", MOORDYN_REFERENCES)
def test_equilibrium_matches_moordyns_settled_line(reference_file):
    """MoorDyn's line settled in the current (50 segments, its node speeds below 1e-9 m/s)
    against the package's equilibrium: the elastic buoy position within 2 mm and the end
    tensions within 0.1 N (largest at 2 m/s, where the lumped chain's chords cut the
    curve; a quarter of that at 100 segments, below)."""
    for case in moordyn_cases(reference_file):
        analysis = analyze(moordyn_system(case), case["current_speed"], 0.0,
                           AnalysisSettings(model="full"))
        offset = np.linalg.norm(np.subtract(analysis.buoy_position_enu,
                                            case["settled_buoy_position"]))
        eq = analysis.equilibrium
        record("MoorDyn settled buoy position [m, abs.]", offset)
        assert offset < 2e-3
        assert abs(float(eq.tension_at_buoy) - case["settled_tension_buoy"]) < 0.1
        assert abs(float(eq.tension_at_anchor) - case["settled_tension_anchor"]) < 0.1


def test_a_buoyant_cable_in_strong_current_needs_the_full_model():
    """The 50 kg buoy on a buoyant cable (900 kg/m^3, R_w = -123) at 2 m/s, the MoorDyn case
    where the three models disagree most: MoorDyn at 50 and 100 segments, extrapolated to
    infinitely many (:func:`richardson`: its error falls as ``1/N^2``), agrees with ``full`` within
    1e-5 in modes 1-5 of both families, and its settled buoy comes 4 times closer to the
    package's equilibrium at 100 segments.  ``taut`` and ``variable_tension`` miss in-plane
    mode 1 by more than the 20 % lock-in band and out-of-plane mode 1 by 8 %; at 0.5 m/s
    all three are within 0.5 %."""
    coarse = next(case for case in moordyn_cases("moordyn_buoyant_reference.json")
                  if case["current_speed"] == 2.0)
    fine, = moordyn_cases("moordyn_buoyant_reference_100seg.json")
    system = moordyn_system(fine)
    assert system == moordyn_system(coarse) and system.cable.density == 900.0
    analyses = {model: analyze(system, 2.0, 0.0, AnalysisSettings(model=model, mode_count=5))
                for model in ("taut", "variable_tension", "full")}
    for family in ("in_plane", "out_of_plane"):
        f50, f100 = (np.asarray(case[f"{family}_hz"], float) for case in (coarse, fine))
        limit = richardson(f50, f100)
        difference = getattr(analyses["full"], f"{family}_hz") / limit - 1
        record(f"MoorDyn extrapolated, buoyant cable, {family}", np.max(np.abs(difference)))
        assert np.max(np.abs(difference)) < 1e-5
        for model in ("taut", "variable_tension"):
            miss = getattr(analyses[model], f"{family}_hz")[0] / limit[0] - 1
            assert miss < (-0.2 if family == "in_plane" else -0.08)
    offsets = [np.linalg.norm(np.subtract(analyses["full"].buoy_position_enu,
                                          case["settled_buoy_position"]))
               for case in (coarse, fine)]
    assert 3.0 < offsets[0] / offsets[1] < 5.0
    slow = next(case for case in moordyn_cases("moordyn_buoyant_reference.json")
                if case["current_speed"] == 0.5)
    for model in ("taut", "variable_tension", "full"):
        analysis = analyze(system, 0.5, 0.0, AnalysisSettings(model=model, mode_count=5))
        for family in ("in_plane", "out_of_plane"):
            difference = getattr(analysis, f"{family}_hz") / np.asarray(slow[f"{family}_hz"]) - 1
            assert np.max(np.abs(difference)) < 5e-3


def test_damped_poles_of_moordyn_are_roots_of_the_full_model():
    """The poles MoorDyn's decays with the true drag show (natural frequency and damping
    ratio; the overdamped ones as real poles, ratio 1) are roots of the full model's
    quadratic problem."""
    compared = 0
    print("\nMoorDyn damped poles vs the full model's nearest root")
    for case in moordyn_cases():
        system = moordyn_system(case)
        speed = case["current_speed"]
        if speed == 0.0:
            continue
        eq = solve_equilibrium(system, speed)
        for family in ("in_plane", "out_of_plane"):
            roots = damped_roots(system, eq, family)
            natural = np.abs(roots) / (2 * math.pi)
            ratio = -roots.real / np.abs(roots)
            poles = case[f"{family}_damped_poles"]   # every moving case has some
            assert poles, f"no damped {family} poles at {speed} m/s, M {case['buoy_mass']} kg"
            for pole in poles:
                distance = np.abs(natural / pole["natural_hz"] - 1) \
                    + np.abs(ratio - pole["damping_ratio"])
                nearest = int(np.argmin(distance))
                print(f"  M {case['buoy_mass']:5.0f} V {speed:3.1f} {family:13s} MoorDyn "
                      f"{pole['natural_hz']:.5f} Hz zeta {pole['damping_ratio']:.4f} "
                      f"(amplitude {pole['relative_amplitude']:.2f}); full "
                      f"{natural[nearest]:.5f} Hz zeta {ratio[nearest]:.4f}")
                strength = "strong" if pole["relative_amplitude"] >= 0.1 else "weak"
                record(f"MoorDyn {strength} damped pole vs full root, natural frequency",
                       abs(natural[nearest] / pole["natural_hz"] - 1))
                record(f"MoorDyn {strength} damped pole vs full root, |delta zeta| (abs.)",
                       abs(ratio[nearest] - pole["damping_ratio"]))
                # a weak pole (a few % of the decay) next to a stronger one is identified
                # less sharply by the extraction
                tolerance = 0.01 if pole["relative_amplitude"] >= 0.1 else 0.03
                assert abs(natural[nearest] / pole["natural_hz"] - 1) < tolerance
                assert abs(ratio[nearest] - pole["damping_ratio"]) < tolerance
                compared += 1
    print(f"  {compared} poles compared")


def test_where_variable_tension_falls_below_the_full_models_last_mode_it_is_refused():
    """An 800 m line of 30 kg/m^3 under a 0.01 L buoy (tension 977-fold from anchor to buoy,
    found by an edge scan): variable_tension's mode 17 lies below the full model's mode 16,
    where the two are joined.  Put in order, it took mode 16's place with a NaN damping ratio
    (the full model's mode 16, damping ratio 0.0817, became mode 17); now refused, naming the
    disagreement."""
    from cable_buoy_ros.physics import InfeasibleSystemError, settings_from_mapping
    from cable_buoy_ros.physics import system_from_mapping
    mapping = {"cable.length": 800.0, "cable.diameter": 0.004, "cable.density": 30.0,
               "cable.normal_drag_coefficient": 0.01, "buoy.mass": 0.0, "buoy.diameter": 0.003,
               "buoy.volume": 1e-5, "gravity": 1.0, "modes.count": 30}
    system, settings = system_from_mapping(mapping), settings_from_mapping(mapping)
    # neither side is resolved there: the full model's mode 16 is 0.1499 Hz against 0.1370
    # at resolution 90, variable_tension's mode 17 falls from 0.156 to 0.148 Hz as its
    # basis grows from 17 to 96 functions
    assert full_modes(system, solve_equilibrium(system, 0.05)).in_plane_hz[15] \
        == pytest.approx(0.149944, rel=1e-5)
    with pytest.raises(InfeasibleSystemError, match="in-plane mode 17 of variable_tension"):
        analyze(system, 0.05, 0.0, settings)
