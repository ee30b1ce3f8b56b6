#!/usr/bin/env python3
"""MoorDyn free-decay reference for the lowest natural frequencies of the cable-buoy system.

Standalone, run by hand (about 25 min for the 12 cases; the test suite only reads its output):

    python test/data/moordyn/make_moordyn_reference.py            # all cases -> JSON
    python test/data/moordyn/make_moordyn_reference.py --check    # extraction self-test only
    python test/data/moordyn/make_moordyn_reference.py --segments 100 --linear-check lin.json
    python test/data/moordyn/make_moordyn_reference.py --merge-linear-check lin.json
    python test/data/moordyn/make_moordyn_reference.py --params config/table1.yaml \
        --cable-density 900 --speeds 0.5 1 2 --decimated-dt 0.1 --decay-time 300 --no-damped \
        --output test/data/moordyn/moordyn_buoyant_reference.json     # another system

``--params`` takes the system from a ROS params file (as ``cable-buoy analyze --params``) with its
buoy mass and volume as given, instead of Table 1 with the R_w = 5 volume; ``--cable-density``
overrides the cable density (the buoy volume is then kept, not recomputed).

For every (current V, buoy mass M) it

1. builds a MoorDyn v2 model: one line of ``--segments`` lumped-mass segments (Table 1 cable,
   tangential drag and added mass zero, no bending stiffness), a fixed anchor on the seabed of
   100 m deep water and the buoy as a free Point (mass M, volume V_B, CdA = C_DB pi d^2/4,
   Ca = C_aB, isotropic); the current is given through the external water-kinematics
   interface (WaveKin = 1), uniform, along +x; RK4 time integration;
2. starts (Init_NoIC) from the package's continuous equilibrium sampled at the nodes and
   settles it dynamically with the current on, in a copy whose drag is scaled
   ``Cd -> a Cd`` and current ``U -> U / sqrt(a)`` (same static drag and drag stiffness,
   damping scaled by sqrt(a); ``a`` puts in-plane mode 1 near 1.4 x critical damping) and weak
   axial segment damping ``BA = -0.2``, until every node moves slower than 2e-10 m/s;
3. moves the settled state (MoorDyn Serialize/Deserialize) into a copy with ``Cd -> 1e-8 Cd``
   and ``U -> 1e4 U`` and ``BA = 0`` (same static drag and drag stiffness, damping 1e-4 of the
   true one), displaces the cable and buoy by ~0.1 mm (in plane: along the in-plane normal of
   the cable; out of plane: along y) with a shape ``sum_k a_k sin(k pi S/L) + b S/L`` (content
   in every low mode) and records a free decay of all node positions every 0.01 s;
4. extracts the frequencies with multichannel ESPRIT (zero-phase FIR low-pass + decimation to
   0.2 s, principal components of the node displacements, shift invariance of the
   block-Hankel signal subspace, least-squares modal amplitudes); the modes are identified by
   the eigenfrequencies of MoorDyn's own equations linearised at the settled state (finite
   differences of MoorDyn's nodal forces, MoorDyn's mass matrices), which also cross-checks
   the values;
5. repeats the decay in a copy with the true drag (``Cd``, ``U``) for the damped frequencies
   and damping ratios of modes 1-3, where they can be identified.

Only one MoorDyn instance runs at a time (single process).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy import signal

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
sys.path.insert(0, str(REPO))

import moordyn  # noqa: E402

from cable_buoy_ros.physics import SystemParameters  # noqa: E402

MOORDYN_VERSION = "2.7.2"  # the pip package installed in the project's venv (log banner)
DEPTH = 100.0              # water depth [m]; anchor on the seabed at z = -DEPTH
UNDAMPED_CD_SCALE = 1e-8   # decay run: Cd * 1e-8, U * 1e4
UNDAMPED_U_SCALE = 1e4
SAMPLE_DT = 0.01           # recording interval of the node positions [s]
DECIMATED_DT = 0.2         # analysis interval after the anti-alias low-pass [s] (Nyquist 2.5 Hz);
                           # --decimated-dt (0.1 for a light cable, whose mode 5 is near 2.8 Hz)
DAMPED_DECIMATED_DT = 0.1  # same for the damped decays (Nyquist 5 Hz)
UNDAMPED_AMPLITUDE = 5e-5  # perturbation scale [m]: geometric nonlinearity (combination tones,
                           # mean shift) ~ a/L relative; numerical noise ~1e-14 m
DAMPED_AMPLITUDE = 2e-4    # [m]: motion velocities << current (linear drag damping)
SETTLE_BA = -0.2           # axial damping (fraction of critical, per segment) while settling
TABLE1_DENSITY = 4104.52   # cable density the default dtM is for; a lighter cable's highest
                           # axial chain mode is faster (omega ~ 1/sqrt(rho_c)): dtM scales along


# ----------------------------------------------------------------------------- system
def system_for(mass: float, given: SystemParameters | None = None) -> SystemParameters:
    """Table 1 system with buoy dry mass ``mass`` and net buoyancy 5 m_e g L; or the ``given``
    system (--params, --cable-density) with buoy dry mass ``mass``, its buoy volume kept."""
    if given is not None:
        return replace(given, buoy=replace(given.buoy, mass=float(mass)))
    base = SystemParameters()
    volume = (5.0 * base.cable_wet_weight_per_length * base.cable.length + mass * base.gravity) \
        / (base.water_density * base.gravity)
    return replace(base, buoy=replace(base.buoy, mass=float(mass), volume=volume))


def settle_drag_scale(system: SystemParameters, speed: float) -> float:
    """``a`` for the settle copy: in-plane pendulum mode near critical damping.

    Linearised in-line drag of the pendulum mode (shape S/L): c = rho U (Cd D L/3 + C_DB A_B);
    virtual mass M' + m' L/3; stiffness from the model frequency is not needed: omega_1 is
    estimated from the net buoyancy, omega^2 = (B - W) / (L (M' + m'L/3)) (rigid pendulum).
    """
    if speed == 0.0:
        return 1.0
    rho = system.water_density
    cable = system.cable
    c_per_u = rho * (cable.normal_drag_coefficient * cable.diameter * cable.length / 3.0
                     + system.buoy.drag_coefficient * system.buoy_frontal_area)
    mass = system.buoy_virtual_mass + system.cable_virtual_mass_per_length * cable.length / 3.0
    omega = math.sqrt(system.net_buoyancy / (cable.length * mass))
    target = 1.4  # damping ratio of in-plane mode 1 while settling (out-of-plane: ~0.7)
    effective_speed = target * 2.0 * mass * omega / c_per_u
    return (effective_speed / speed) ** 2


def input_file(path: Path, system: SystemParameters, segments: int, dt: float, cd_scale: float,
               internal_damping: float, buoy_position) -> None:
    """Write a MoorDyn v2 input file (external water kinematics, RK4)."""
    cable, buoy = system.cable, system.buoy
    mass_per_length = system.cable_mass_per_length
    cd = cable.normal_drag_coefficient * cd_scale
    cda = buoy.drag_coefficient * system.buoy_frontal_area * cd_scale
    x, y, z = (float(v) for v in buoy_position)
    text = f"""--------------------- MoorDyn Input File ------------------------------------
Cable-buoy system of the paper (Table 1), buoy as a free point
----------------------- LINE TYPES ------------------------------------------
TypeName   Diam    Mass/m     EA         BA/-zeta    EI         Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)        (N-s/-)     (N-m^2)    (-)    (-)    (-)     (-)
cable  {cable.diameter!r}  {mass_per_length!r}  {cable.axial_stiffness!r}  {internal_damping!r}  0.0  {cd!r}  {cable.added_mass_coefficient!r}  0.0  0.0
---------------------- POINT PROPERTIES --------------------------------
ID    Type      X       Y       Z       Mass   Volume  CdA    Ca
(#)   (-)       (m)     (m)     (m)     (kg)   (m^3)   (m^2)  (-)
1     Fixed  0.0  0.0  {-DEPTH!r}  0  0  0  0
2     Free  {x!r}  {y!r}  {z - DEPTH!r}  {buoy.mass!r}  {system.buoy_displaced_volume!r}  {cda!r}  {buoy.added_mass_coefficient!r}
---------------------- LINES ----------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (#)      (#)       (m)       (-)     (-)
1     cable  1  2  {cable.length!r}  {segments}  -
---------------------- OPTIONS -----------------------------------------
0             writeLog
RK4           tScheme
{dt!r}        dtM
{system.gravity!r}    g
{system.water_density!r}    WtrDnsty
{DEPTH!r}     WtrDpth
1             WaveKin     external water kinematics (set through the API)
0             Currents
0.0           TmaxIC      no IC solve: Init_NoIC and a dynamic settle instead
1             disableOutTime
------------------------- need this line --------------------------------------
"""
    path.write_text(text)


class Model:
    """One MoorDyn instance (line 1, buoy point 2) with a uniform current set through the API."""

    def __init__(self, path: Path, current_x: float, quiet: bool = True):
        self.instance = moordyn.Create(str(path))
        if quiet:
            moordyn.SetVerbosity(self.instance, moordyn.LEVEL_NONE)
        moordyn.Init_NoIC(self.instance, [], [])
        moordyn.ExternalWaveKinInit(self.instance)
        self.kin_points = len(moordyn.ExternalWaveKinGetCoordinates(self.instance))
        self.line = moordyn.GetLine(self.instance, 1)
        self.point = moordyn.GetPoint(self.instance, 2)
        self.nodes = moordyn.GetLineNumberNodes(self.line)
        self.time = 0.0
        self.set_current(current_x)

    def set_current(self, current_x: float) -> None:
        # uniform flow: the same velocity at every kinematics point (line nodes and points)
        moordyn.ExternalWaveKinSet(self.instance, [[float(current_x), 0.0, 0.0]] * self.kin_points,
                                   [[0.0, 0.0, 0.0]] * self.kin_points, self.time)

    def step(self, duration: float) -> None:
        moordyn.Step(self.instance, [], [], self.time, duration)
        self.time += duration

    def positions(self) -> np.ndarray:
        return np.array([moordyn.GetLineNodePos(self.line, i) for i in range(self.nodes)])

    def velocities(self) -> np.ndarray:
        return np.array([moordyn.GetLineNodeVel(self.line, i) for i in range(self.nodes)])

    def segment_tensions(self) -> np.ndarray:
        """|T| of the end segments and node averages (MoorDyn's getNodeTen)."""
        return np.array([np.linalg.norm(moordyn.GetLineNodeTen(self.line, i))
                         for i in range(self.nodes)])

    def serialize(self) -> bytes:
        return bytes(moordyn.Serialize(self.instance))

    def deserialize(self, data: bytes) -> None:
        moordyn.Deserialize(self.instance, data)
        # the integrator time comes with the state; keep ours in step with it
        self.time = float(np.frombuffer(data, dtype=np.float64)[1])

    def close(self) -> None:
        moordyn.Close(self.instance)


def displaced_state(data: bytes, positions: np.ndarray, new_positions: np.ndarray) -> bytes:
    """Serialized state with node positions replaced.

    MoorDyn serialises doubles as IEEE-754 (pack754) little-endian words; every stored copy of a
    node's position (the integrator's state r0, the Line's and the Point's own r) is an (x, y, z)
    triple that matches the node's current position bit for bit, so each is found and replaced.
    Nodes 1..N (internal nodes and the buoy); node 0 is the fixed anchor.
    """
    words = np.frombuffer(data, dtype=np.float64).copy()
    for node in range(1, len(positions)):
        x, y, z = positions[node]
        hits = np.nonzero(words == z)[0]
        hits = hits[(hits >= 2) & (words[hits - 2] == x) & (words[hits - 1] == y)]
        if len(hits) == 0:
            raise RuntimeError(f"node {node}: position not found in the serialized state")
        for hit in hits:
            words[hit - 2:hit + 1] = new_positions[node]
    return words.tobytes()


def perturbation(positions: np.ndarray, length: float, direction: str, amplitude: float,
                 seed: int) -> np.ndarray:
    """Node displacements (N+1 x 3) of shape sum_k a_k sin(k pi S/L) + b S/L, k = 1..6."""
    nodes = len(positions)
    arc = np.linspace(0.0, length, nodes)
    rng = np.random.default_rng(seed)
    coefficients = amplitude * rng.uniform(0.5, 1.0, 6) * rng.choice([-1.0, 1.0], 6)
    shape = sum(c * np.sin((k + 1) * math.pi * arc / length) for k, c in enumerate(coefficients))
    shape = shape + amplitude * 1.5 * arc / length
    if direction == "y":
        vectors = np.tile([0.0, 1.0, 0.0], (nodes, 1))
    else:
        tangent = np.gradient(positions, axis=0)
        tangent /= np.linalg.norm(tangent, axis=1)[:, None]
        vectors = np.column_stack([-tangent[:, 2], np.zeros(nodes), tangent[:, 0]])
    displacement = shape[:, None] * vectors
    displacement[0] = 0.0
    return displacement


# ----------------------------------------------------------------------------- extraction
def lowpass_decimate(records: np.ndarray, dt: float, new_dt: float) -> np.ndarray:
    """Zero-phase FIR low-pass (cut-off 0.8 x the new Nyquist) and decimation; only the part of
    the record where the filter is fully inside the data is kept (no edge transients).  An LTI
    filter changes amplitudes and phases of the modal sinusoids, never their frequencies."""
    factor = int(round(new_dt / dt))
    if factor <= 1:
        return records
    nyquist_new = 0.5 / new_dt
    taps = signal.firwin(32 * factor + 1, 0.8 * nyquist_new, window=("kaiser", 10.0), fs=1.0 / dt)
    filtered = signal.fftconvolve(records, taps[:, None], mode="valid", axes=0)
    return filtered[::factor]


def esprit(records: np.ndarray, dt: float, order: int | None = None, components: int = 12,
           max_order: int = 40, rel_threshold: float = 1e-7):
    """Multichannel ESPRIT.

    records: (samples, channels) real.  Returns (poles z, amplitudes (poles, channels) complex,
    singular values).  The signal subspace is taken from the principal components of the
    channels, embedded in a block Hankel matrix of ``rows`` time lags; its order (number of
    complex exponentials) is the number of singular values above ``rel_threshold`` x the largest
    (noise-free simulation data: a sharp gap) unless ``order`` is given.
    """
    samples = records.shape[0]
    centered = records
    u, s, vt = np.linalg.svd(centered, full_matrices=False)
    keep = min(components, int(np.sum(s > 1e-10 * s[0])))
    reduced = u[:, :keep] * s[:keep]
    rows = min(samples // 3, max(2 * max_order, 60))
    cols = samples - rows + 1
    hankel = np.empty((rows * keep, cols))
    for lag in range(rows):
        hankel[lag * keep:(lag + 1) * keep] = reduced[lag:lag + cols].T
    uh, sh, _ = np.linalg.svd(hankel, full_matrices=False)
    if order is None:
        order = int(np.sum(sh > rel_threshold * sh[0]))
        order = min(order, max_order)
    basis = uh[:, :order]
    upper, lower = basis[:-keep], basis[keep:]
    phi = np.linalg.lstsq(upper, lower, rcond=None)[0]
    poles = np.linalg.eigvals(phi)
    # least-squares amplitudes of all original channels
    times = np.arange(samples)
    vandermonde = poles[None, :] ** times[:, None]
    amplitudes = np.linalg.lstsq(vandermonde, records.astype(complex), rcond=None)[0]
    return poles, amplitudes, sh


def pole_table(poles: np.ndarray, amplitudes: np.ndarray, dt: float):
    """Positive-frequency poles as dicts: hz (damped), zeta, natural hz, amplitude (rms over
    channels of 2|A|), sorted by frequency."""
    table = []
    for pole, amp in zip(poles, amplitudes):
        if pole.imag < 0.0:
            continue
        logz = np.log(pole)
        sigma, omega_d = -logz.real / dt, logz.imag / dt
        omega_n = math.hypot(sigma, omega_d)
        table.append({
            "hz": omega_d / (2.0 * math.pi),
            "natural_hz": omega_n / (2.0 * math.pi),
            "zeta": sigma / omega_n if omega_n > 0 else 0.0,
            "real": abs(pole.imag) < 1e-12,
            "amplitude": float((2.0 if pole.imag > 0 else 1.0) * np.sqrt(np.mean(np.abs(amp) ** 2))),
            "vector": amp,
        })
    table.sort(key=lambda item: item["hz"])
    return table


def undamped_frequencies(records: np.ndarray, dt: float, count: int = 5, min_hz: float = 0.005,
                         expected=None, decimated_dt: float = DECIMATED_DT):
    """The ``count`` lowest modal frequencies of an undamped record, with diagnostics.

    Without ``expected``: the ``count`` lowest poles whose amplitude exceeds 0.5 % of the largest.
    With ``expected`` (the eigenfrequencies of MoorDyn's linearised equations, see
    :func:`linearized_frequencies`): for each, the ESPRIT pole nearest to it among the poles
    above 0.1 % of the largest amplitude.  This identification rejects the aliases of the
    cable's axial modes (25-800 Hz, weakly excited, aliased by any practical sampling rate
    into the band: e.g. 100.09 Hz -> 0.094 Hz at 100 Hz sampling).  ``decimated_dt`` is the
    analysis interval after the anti-alias low-pass.
    """
    decimated = lowpass_decimate(records, dt, decimated_dt)
    poles, amplitudes, sv = esprit(decimated, decimated_dt)
    table = pole_table(poles, amplitudes, decimated_dt)
    largest = max(item["amplitude"] for item in table if item["hz"] < 0.44 / decimated_dt)
    if expected is None:
        modes = [item for item in table
                 if item["hz"] > min_hz and item["amplitude"] > 5e-3 * largest]
        return modes[:count], table, sv
    significant = [item for item in table if item["hz"] > min_hz
                   and item["amplitude"] > 1e-3 * largest]
    modes = [min(significant, key=lambda item: abs(item["hz"] / f - 1.0))
             for f in expected[:count]]
    return modes, table, sv


def extraction_self_test(duration: float = 300.0, verbose: bool = True) -> dict:
    """ESPRIT on synthetic records like the decays: 7 undamped modes (0.04-2.4 Hz) with mode
    shapes sin(k pi S/L) on 50 channels, an axial-like 5.8 Hz and a 30 Hz component (filtered
    out), a static offset, and 1e-9 relative noise; then damped modes (zeta 0.05-0.8)."""
    rng = np.random.default_rng(1)
    times = np.arange(0.0, duration, SAMPLE_DT)
    arc = np.linspace(0.0, 1.0, 51)[1:]
    errors = {}
    for label, base in (("M=200-like", 0.0417), ("M=0-like", 0.0946)):
        freqs = np.array([base, 0.411, 0.815, 1.221, 1.627, 2.03, 2.44]) * rng.uniform(0.99, 1.01)
        records = np.zeros((len(times), len(arc)))
        for k, f in enumerate(freqs):
            shape = np.sin((k + 0.7) * math.pi * arc) + (0.5 if k == 0 else 0.0) * arc
            records += rng.uniform(1e-3, 5e-3) * np.cos(2 * math.pi * f * times[:, None]
                                                        + rng.uniform(0, 6.3)) * shape
        records += 1e-4 * np.cos(2 * math.pi * 5.8 * times[:, None]) * arc
        records += 1e-5 * np.cos(2 * math.pi * 30.0 * times[:, None]) * np.sin(3 * arc)
        records += 2e-6
        records += 1e-9 * 5e-3 * rng.standard_normal(records.shape)
        modes, _, _ = undamped_frequencies(records, SAMPLE_DT)
        found = np.array([m["hz"] for m in modes])
        errors[label] = float(np.max(np.abs(found / freqs[:5] - 1.0)))
        # also with a record as short as the one used for M = 0 (see run_case)
    # damped modes
    freqs = np.array([0.07, 0.42, 0.82])
    zetas = np.array([0.3, 0.6, 0.2])
    times_d = np.arange(0.0, 60.0, SAMPLE_DT)
    records = np.zeros((len(times_d), len(arc)))
    for k, (f, z) in enumerate(zip(freqs, zetas)):
        wn = 2 * math.pi * f / math.sqrt(1 - z * z)
        shape = np.sin((k + 0.7) * math.pi * arc)
        records += 3e-3 * np.exp(-z * wn * times_d[:, None]) * np.cos(
            2 * math.pi * f * times_d[:, None] + 0.3 * k) * shape
    records += 1e-3 * np.exp(-2.0 * times_d[:, None]) * arc  # an overdamped (real) pole
    decimated = lowpass_decimate(records, SAMPLE_DT, DAMPED_DECIMATED_DT)
    poles, amps, _ = esprit(decimated, DAMPED_DECIMATED_DT)
    table = [m for m in pole_table(poles, amps, DAMPED_DECIMATED_DT) if m["hz"] > 0.01]
    damped_errors = []
    for f, z in zip(freqs, zetas):
        best = min(table, key=lambda m: abs(m["hz"] - f))
        damped_errors.append((abs(best["hz"] / f - 1), abs(best["zeta"] / z - 1)))
    errors["damped_hz"] = float(max(e[0] for e in damped_errors))
    errors["damped_zeta"] = float(max(e[1] for e in damped_errors))
    if verbose:
        print("extraction self-test (max relative error):", json.dumps(errors))
    return errors


# ----------------------------------------------------------------------------- one case
def settled_state(system, speed, segments, dt, workdir: Path, log, settle_time=None):
    """Dynamic settle with the current on; returns (state bytes, positions, info)."""
    from cable_buoy_ros.physics.equilibrium import solve_equilibrium

    # start from the continuous equilibrium of the package (stretch included) sampled at the
    # nodes: the discrete equilibrium differs by O(l^2), so little axial (buoy bouncing) energy
    # is put in; the axial modes have no drag damping and only weak segment damping.
    start_shape = solve_equilibrium(system, speed, steps=segments)
    buoy = np.array([start_shape.horizontal[-1], 0.0, start_shape.vertical[-1]])
    a = settle_drag_scale(system, speed)
    path = workdir / "settle.txt"
    input_file(path, system, segments, dt, a, SETTLE_BA, buoy)
    model = Model(path, speed / math.sqrt(a))
    initial = model.positions()
    target = initial.copy()
    target[:, 0] = initial[0, 0] + start_shape.horizontal
    target[:, 2] = initial[0, 2] + start_shape.vertical
    target[0] = initial[0]
    model.deserialize(displaced_state(model.serialize(), initial, target))
    # settle until the largest node speed is below 2e-10 m/s (at least 30 s, at most 300 s)
    chunk = 5.0
    history = []
    while True:
        model.step(chunk)
        speed_max = float(np.max(np.abs(model.velocities())))
        history.append((model.time, speed_max))
        if settle_time is not None:
            if model.time >= settle_time - 1e-9:
                break
        elif (model.time >= 30.0 and speed_max < 2e-10) or model.time >= 300.0:
            break
    positions = model.positions()
    tensions = model.segment_tensions()
    info = {
        "settle_drag_scale": a,
        "settle_time_s": model.time,
        "residual_node_speed_m_s": history[-1][1],
        "node_speed_history": history[-6:],
    }
    # segment tensions: getNodeTen(0) = T of segment 0, getNodeTen(N) = T of segment N-1,
    # internal nodes the average of the two segments; extrapolate half a segment to the ends.
    n = len(tensions) - 1
    seg_top, seg_top2 = tensions[n], 2.0 * tensions[n - 1] - tensions[n]
    seg_bot, seg_bot2 = tensions[0], 2.0 * tensions[1] - tensions[0]
    info["tension_buoy"] = float(1.5 * seg_top - 0.5 * seg_top2)
    info["tension_anchor"] = float(1.5 * seg_bot - 0.5 * seg_bot2)
    info["model_buoy_position"] = buoy.tolist()
    data = model.serialize()
    model.close()
    log(f"    settled in {info['settle_time_s']:.0f} s (a = {a:.4g}): residual node speed "
        f"{info['residual_node_speed_m_s']:.2e} m/s, buoy {np.round(positions[-1] - positions[0], 4)}")
    return data, positions, info


def free_decay(system, speed, segments, dt, workdir, state, positions, direction, duration,
               cd_scale, u_scale, amplitude, seed):
    """Perturb the settled ``state`` and record node positions for ``duration`` s.

    Returns displacement records (samples, channels): direction 'xz' -> x and z of nodes 1..N,
    'y' -> y of nodes 1..N.
    """
    path = workdir / "decay.txt"
    input_file(path, system, segments, dt, cd_scale, 0.0, positions[-1] - positions[0])
    model = Model(path, speed * u_scale)
    displacement = perturbation(positions, system.cable.length, direction, amplitude, seed)
    model.deserialize(displaced_state(state, positions, positions + displacement))
    moved = model.positions()
    if np.max(np.abs(moved - positions - displacement)) > 1e-12:
        raise RuntimeError("perturbed state was not applied")
    steps = int(round(duration / SAMPLE_DT))
    out = np.empty((steps + 1, len(positions) - 1, 3))
    out[0] = moved[1:]
    line = model.line
    nodes = model.nodes
    get = moordyn.GetLineNodePos
    for k in range(1, steps + 1):
        model.step(SAMPLE_DT)
        out[k] = [get(line, i) for i in range(1, nodes)]
    model.close()
    out -= positions[1:][None]
    if os.environ.get("MOORDYN_REF_SAVE"):  # keep the raw records for offline checks
        name = f"{system.buoy.mass:g}_{speed:g}_{direction}_{cd_scale:g}_{segments}.npy"
        np.save(Path(os.environ["MOORDYN_REF_SAVE"]) / name, out)
    if direction == "y":
        return out[:, :, 1]
    return np.concatenate([out[:, :, 0], out[:, :, 2]], axis=1)


def linearized_frequencies(system, speed, segments, dt, workdir, state, positions,
                           cd_scale=UNDAMPED_CD_SCALE, u_scale=UNDAMPED_U_SCALE, step=1e-7):
    """Cross-check: eigenfrequencies of MoorDyn's own equations linearised at the settled state.

    The stiffness is a central finite difference of MoorDyn's nodal forces (internal nodes:
    Line Fnet; buoy: Point Fnet, which includes the end node), each force taken after a single
    1e-12 s step from a state with one coordinate moved by ``step``; the mass matrices are
    MoorDyn's (node mass with normal added mass, point mass with its own and the end node's).
    Drag stiffness is included (the undamped copy: Cd x 1e-8, U x 1e4); damping is not.
    Returns (in-plane Hz, out-of-plane Hz, axial-type Hz), ascending, from K phi = w^2 M phi.
    """
    from scipy.linalg import eig

    path = workdir / "linear.txt"
    input_file(path, system, segments, dt, cd_scale, 0.0, positions[-1] - positions[0])
    model = Model(path, speed * u_scale)
    nodes = len(positions)
    free = nodes - 1                      # nodes 1..N (N = buoy)

    def forces(new_positions):
        model.deserialize(displaced_state(state, positions, new_positions))
        model.step(1e-12)
        f = np.array([moordyn.GetLineNodeForce(model.line, i) for i in range(1, nodes - 1)]
                     + [moordyn.GetPointForce(model.point)])
        return f.reshape(-1)

    stiffness = np.empty((3 * free, 3 * free))
    for j in range(3 * free):
        node, axis = divmod(j, 3)
        plus, minus = positions.copy(), positions.copy()
        plus[node + 1, axis] += step
        minus[node + 1, axis] -= step
        stiffness[:, j] = -(forces(plus) - forces(minus)) / (2.0 * step)
    model.deserialize(state)
    model.step(1e-12)
    mass = np.zeros_like(stiffness)
    for i in range(1, nodes - 1):
        mass[3 * (i - 1):3 * i, 3 * (i - 1):3 * i] = moordyn.GetLineNodeM(model.line, i)
    mass[-3:, -3:] = moordyn.GetPointM(model.point)
    model.close()
    values, vectors = eig(stiffness, mass)
    omega2 = values.real
    keep = omega2 > 0
    hz = np.sqrt(omega2[keep]) / (2.0 * math.pi)
    vectors = vectors[:, keep]
    y_share = np.linalg.norm(vectors[1::3], axis=0) / np.linalg.norm(vectors, axis=0)
    # in-plane modes: transverse (normal to the cable) vs axial-type (tangential motion)
    tangent = np.gradient(positions, axis=0)[1:]
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    v3 = vectors.reshape(free, 3, -1)
    tangential = np.abs(np.einsum("nk,nkm->nm", tangent, v3))
    tan_share = np.linalg.norm(tangential, axis=0) / np.linalg.norm(vectors, axis=0)
    order = np.argsort(hz)
    out_plane = [float(hz[i]) for i in order if y_share[i] > 0.5]
    in_plane = [float(hz[i]) for i in order if y_share[i] <= 0.5 and tan_share[i] < 0.5]
    axial = [float(hz[i]) for i in order if y_share[i] <= 0.5 and tan_share[i] >= 0.5]
    imag = float(np.max(np.abs(values.imag) / np.maximum(np.abs(values.real), 1e-300)))
    return in_plane, out_plane, axial, imag


def axial_frequency(system) -> float:
    """Buoy bouncing on the cable's axial stiffness (cable mass lumped 1/3 at the buoy) [Hz]."""
    mass = system.buoy.mass + system.buoy.added_mass_coefficient * system.water_density \
        * system.buoy_displaced_volume + system.cable_mass_per_length * system.cable.length / 3.0
    return math.sqrt(system.cable.axial_stiffness / system.cable.length / mass) / (2 * math.pi)


def damped_modes(records, undamped_hz, dt=SAMPLE_DT, modes=3):
    """Damped frequency and damping ratio of modes 1..``modes`` from a true-drag decay.

    Each undamped mode k is matched to the oscillatory pole whose natural frequency is closest
    to f_k (within 15 %); a mode is reported only if it is oscillatory (zeta < 0.9), has an
    amplitude above 1 % of the largest, and the same pole (within 1 % in frequency, 5 % in zeta)
    is found from ESPRIT with two different model orders.
    """
    decimated = lowpass_decimate(records, dt, DAMPED_DECIMATED_DT)
    results, reasons = [], []
    poles, amps, sv = esprit(decimated, DAMPED_DECIMATED_DT, rel_threshold=1e-6, max_order=30)
    table = pole_table(poles, amps, DAMPED_DECIMATED_DT)
    order = int(np.sum(sv > 1e-6 * sv[0]))
    poles2, amps2, _ = esprit(decimated, DAMPED_DECIMATED_DT, order=min(order + 6, 36),
                              max_order=36)
    table2 = pole_table(poles2, amps2, DAMPED_DECIMATED_DT)
    largest = max(item["amplitude"] for item in table)
    used = set()
    for k in range(modes):
        target = undamped_hz[k]
        candidates = [m for m in table if not m["real"] and m["hz"] > 0 and id(m) not in used]
        if not candidates:
            reasons.append(f"mode {k + 1}: no oscillatory pole (overdamped)")
            continue
        best = min(candidates, key=lambda m: abs(m["natural_hz"] / target - 1.0))
        check = [m for m in table2 if not m["real"]
                 and abs(m["hz"] / best["hz"] - 1.0) < 0.01
                 and abs(m["zeta"] / best["zeta"] - 1.0) < 0.05]
        if abs(best["natural_hz"] / target - 1.0) > 0.15 or best["amplitude"] < 0.01 * largest:
            reasons.append(f"mode {k + 1}: no significant oscillatory pole with natural frequency "
                           f"near {target:.4f} Hz (overdamped or too heavily damped)")
        elif best["zeta"] >= 0.9:
            reasons.append(f"mode {k + 1}: pole at zeta = {best['zeta']:.2f} (too heavily damped)")
        elif not check:
            reasons.append(f"mode {k + 1}: estimate not stable against the model order")
        else:
            used.add(id(best))
            results.append({"mode": k + 1, "hz": round(best["hz"], 6),
                            "damping_ratio": round(best["zeta"], 5),
                            "natural_hz": round(best["natural_hz"], 6)})
    return results, reasons, table


def run_case(speed, mass, segments, dt, workdir, log, decay_time=None, damped=True,
             settle_time=None, families=("in_plane", "out_of_plane"), given=None,
             decimated_dt=DECIMATED_DT):
    system = system_for(mass, given)
    start = time.perf_counter()
    state, positions, info = settled_state(system, speed, segments, dt, workdir, log, settle_time)
    settle_wall = time.perf_counter() - start
    f_axial = axial_frequency(system)
    if decay_time is None:
        # >= ~12 cycles of the slowest mode (in-plane 1: 0.038 Hz at M = 200, 2 m/s)
        decay_time = {0.0: 200.0, 50.0: 240.0}.get(float(mass), 320.0)
    case = {
        "current_speed": speed,
        "buoy_mass": mass,
        "buoy_volume": system.buoy_displaced_volume,
        "cable_density": system.cable.density,
    }
    family_wall = {}
    diagnostics = {"settle": info, "axial_buoy_mode_hz_estimate": f_axial}
    # mode identification: eigenfrequencies of MoorDyn's equations linearised at the settled
    # state (drag stiffness included); the free decays give the values reported
    t0 = time.perf_counter()
    lin_in, lin_out, lin_axial, lin_imag = linearized_frequencies(
        system, speed, segments, dt, workdir, state, positions)
    linear = {"in_plane": lin_in, "out_of_plane": lin_out}
    diagnostics["linearized"] = {"in_plane_hz": lin_in[:8], "out_of_plane_hz": lin_out[:8],
                                 "axial_type_hz": lin_axial[:3],
                                 "max_rel_imag_omega2": lin_imag,
                                 "wall_time_s": time.perf_counter() - t0}
    log(f"    linearised: in {np.round(lin_in[:5], 5)} out {np.round(lin_out[:5], 5)} "
        f"({time.perf_counter() - t0:.0f} s wall)")
    for family, direction, seed in (("in_plane", "xz", 11), ("out_of_plane", "y", 12)):
        if family not in families:
            continue
        t0 = time.perf_counter()
        records = free_decay(system, speed, segments, dt, workdir, state, positions, direction,
                             decay_time, UNDAMPED_CD_SCALE, UNDAMPED_U_SCALE, UNDAMPED_AMPLITUDE, seed)
        family_wall[family] = time.perf_counter() - t0
        expected = linear[family]
        modes, table, _ = undamped_frequencies(records, SAMPLE_DT, expected=expected,
                                               decimated_dt=decimated_dt)
        # the same from the first 60 % of the record: the spread is an accuracy estimate
        part = records[: int(0.6 * len(records))]
        modes_part, _, _ = undamped_frequencies(part, SAMPLE_DT, expected=expected,
                                                decimated_dt=decimated_dt)
        hz = [m["hz"] for m in modes]
        spread = max(abs(a["hz"] / b["hz"] - 1.0) for a, b in zip(modes, modes_part))
        deviation = max(abs(f / g - 1.0) for f, g in zip(hz, expected))
        if deviation > 1e-3:
            log(f"    WARNING {family}: free decay and linearisation differ by {deviation:.1e}")
        case[f"{family}_hz"] = [round(f, 7) for f in hz]
        case[f"{family}_hz_linearized"] = [round(f, 7) for f in expected[:5]]
        matched = {id(m) for m in modes}
        diagnostics[f"{family}_poles"] = [
            {"hz": round(m["hz"], 6), "zeta": float(f"{m['zeta']:.3g}"),
             "amplitude": float(f"{m['amplitude']:.3g}"), "mode": id(m) in matched}
            for m in table if m["hz"] > 0.005]
        diagnostics[f"{family}_record_split_spread"] = spread
        diagnostics[f"{family}_decay_vs_linearized"] = deviation
        case[f"{family}_decay_vs_linearized_max_rel"] = float(f"{deviation:.2g}")
        log(f"    {family}: {np.round(hz, 5)} Hz (split spread {spread:.1e}, vs linearised "
            f"{deviation:.1e}, {family_wall[family]:.0f} s wall)")
    if damped and speed == 0.0:
        reason = ("V = 0: the quadratic drag has no linear damping (relative velocity = motion "
                  "velocity), the decay is amplitude dependent; no linear damping ratio")
        case["in_plane_damped_omitted"] = reason
        case["out_of_plane_damped_omitted"] = reason
    elif damped:
        for family, direction, seed in (("in_plane", "xz", 21), ("out_of_plane", "y", 22)):
            records = free_decay(system, speed, segments, dt, workdir, state, positions, direction,
                                 60.0, 1.0, 1.0, DAMPED_AMPLITUDE, seed)
            results, reasons, table = damped_modes(records, case[f"{family}_hz"])
            case[f"{family}_damped"] = results
            if reasons:
                case[f"{family}_damped_omitted"] = "; ".join(reasons)
            largest = max(m["amplitude"] for m in table)
            case[f"{family}_damped_poles"] = [
                {"hz": round(m["hz"], 5), "damping_ratio": round(min(m["zeta"], 1.0), 4),
                 "natural_hz": round(m["natural_hz"], 5),
                 "relative_amplitude": float(f"{m['amplitude'] / largest:.3g}")}
                for m in table if m["amplitude"] > 0.01 * largest]
            diagnostics[f"{family}_damped_poles"] = [
                {"hz": round(m["hz"], 5), "zeta": round(m["zeta"], 4),
                 "natural_hz": round(m["natural_hz"], 5),
                 "amplitude": float(f"{m['amplitude']:.3g}")} for m in table]
            log(f"    {family} damped: {results} {reasons}")
    anchor = positions[0]
    case["settled_buoy_position"] = [round(v, 6) for v in (positions[-1] - anchor).tolist()]
    case["settled_tension_buoy"] = round(info["tension_buoy"], 4)
    case["settled_tension_anchor"] = round(info["tension_anchor"], 4)
    case["wall_time_s"] = round(time.perf_counter() - start, 1)
    case["benchmark_wall_time_s"] = round(settle_wall + next(iter(family_wall.values())), 1)
    case["decay_time_s"] = decay_time
    case["settle_time_s"] = info["settle_time_s"]
    return case, diagnostics


def merge_segment_study(output: Path, checks_path: Path) -> None:
    """Richardson extrapolation N -> infinity of the lumped-mass discretisation error.

    The lumped-mass error of the n-th mode is ~ c_n / N^2 (a string of N segments:
    f_N / f = sin(n pi / 2N) / (n pi / 2N)), so from the linearised frequencies at 50 and 100
    segments f_inf = f_100 + (f_100 - f_50) / 3; the free-decay 50-segment values are scaled by
    f_inf / f_50 (linearised).  Where 200 segments were run, f_200 checks the extrapolation.
    """
    result = json.loads(output.read_text())
    checks = json.loads(checks_path.read_text())

    def find(case, segments):
        for c in checks:
            if (c["segments"] == segments and c["current_speed"] == case["current_speed"]
                    and c["buoy_mass"] == case["buoy_mass"]):
                return c
        return None

    for case in result["cases"]:
        coarse, fine, finest = find(case, 50), find(case, 100), find(case, 200)
        if coarse is None or fine is None:
            continue
        study = {}
        for family in ("in_plane", "out_of_plane"):
            f50 = np.array(coarse[f"{family}_hz"][:5])
            f100 = np.array(fine[f"{family}_hz"][:5])
            f_inf = f100 + (f100 - f50) / 3.0
            case[f"{family}_hz_extrapolated"] = [
                round(float(v), 7) for v in np.array(case[f"{family}_hz"]) * f_inf / f50]
            study[family] = {"50": f50.round(7).tolist(), "100": f100.round(7).tolist(),
                             "change_50_to_100": (f100 / f50 - 1.0).round(6).tolist(),
                             "extrapolated_vs_50": (f_inf / f50 - 1.0).round(6).tolist()}
            if finest is not None:
                f200 = np.array(finest[f"{family}_hz"][:5])
                study[family]["200"] = f200.round(7).tolist()
                study[family]["extrapolated_vs_200"] = (f_inf / f200 - 1.0).round(7).tolist()
        case["segment_study_linearized"] = study
    output.write_text(json.dumps(result, indent=1, default=float) + "\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=50)
    parser.add_argument("--dt", type=float, default=None, help="MoorDyn dtM [s]")
    parser.add_argument("--speeds", type=float, nargs="*", default=[0.0, 0.5, 1.0, 2.0])
    parser.add_argument("--masses", type=float, nargs="*", default=None,
                        help="buoy dry masses [kg] (default 50 200 0; with --params the file's)")
    parser.add_argument("--params", type=Path, default=None,
                        help="ROS params file (as cable-buoy analyze): the system as given, "
                             "buoy volume included, instead of Table 1 with the R_w = 5 volume")
    parser.add_argument("--cable-density", type=float, default=None,
                        help="cable density [kg/m^3] instead of the file's or Table 1's "
                             "(the buoy volume is kept)")
    parser.add_argument("--decimated-dt", type=float, default=DECIMATED_DT,
                        help="analysis interval of the undamped decays [s] (Nyquist 1/2dt)")
    parser.add_argument("--output", type=Path, default=HERE / "moordyn_reference.json")
    parser.add_argument("--diagnostics", type=Path, default=Path(tempfile.gettempdir())
                        / "moordyn_reference_diagnostics.json")
    parser.add_argument("--check", action="store_true", help="only the extraction self-test")
    parser.add_argument("--no-damped", action="store_true")
    parser.add_argument("--decay-time", type=float, default=None)
    parser.add_argument("--settle-time", type=float, default=None)
    parser.add_argument("--families", nargs="*", default=["in_plane", "out_of_plane"])
    parser.add_argument("--linear-check", type=Path, default=None,
                        help="instead of free decays: settle each case and write the "
                             "eigenfrequencies of MoorDyn's linearised equations to this JSON")
    parser.add_argument("--merge-linear-check", type=Path, default=None,
                        help="add the segment study of a --linear-check JSON (50, 100 and, "
                             "where run, 200 segments) to --output; no simulation")
    args = parser.parse_args(argv)
    if args.merge_linear_check is not None:
        merge_segment_study(args.output, args.merge_linear_check)
        return 0
    given = None
    if args.params is not None or args.cable_density is not None:
        if args.params is not None:
            from cable_buoy_ros.tools.cli import load_model
            given = load_model(str(args.params))[0]
        else:
            given = SystemParameters()
        if args.cable_density is not None:
            given = replace(given, cable=replace(given.cable, density=args.cable_density))
    masses = args.masses if args.masses is not None else (
        [50.0, 200.0, 0.0] if args.params is None else [given.buoy.mass])
    accuracy = extraction_self_test() if args.linear_check is None else None
    if args.check:
        return 0
    density = given.cable.density if given is not None else TABLE1_DENSITY
    dt = args.dt or 3e-4 * 50.0 / args.segments * math.sqrt(min(1.0, density / TABLE1_DENSITY))
    workdir = Path(tempfile.mkdtemp(prefix="moordyn_ref_"))

    def log(text):
        print(text, flush=True)

    if args.linear_check is not None:
        checks = json.loads(args.linear_check.read_text()) if args.linear_check.exists() else []
        for mass in masses:
            for speed in args.speeds:
                system = system_for(mass, given)
                t0 = time.perf_counter()
                state, positions, info = settled_state(system, speed, args.segments, dt,
                                                       workdir, log, args.settle_time)
                in_plane, out_plane, axial, imag = linearized_frequencies(
                    system, speed, args.segments, dt, workdir, state, positions)
                entry = {"segments": args.segments, "current_speed": speed, "buoy_mass": mass,
                         "in_plane_hz": in_plane[:8], "out_of_plane_hz": out_plane[:8],
                         "axial_type_hz": axial[:3], "max_rel_imag_omega2": imag,
                         "residual_node_speed": info["residual_node_speed_m_s"],
                         "wall_time_s": round(time.perf_counter() - t0, 1)}
                log(f"    linearised: in {np.round(in_plane[:6], 5)} out {np.round(out_plane[:6], 5)}"
                    f" axial {np.round(axial[:2], 3)} (imag {imag:.1e})")
                checks = [c for c in checks if not (c["segments"] == args.segments and
                          c["current_speed"] == speed and c["buoy_mass"] == mass)] + [entry]
                args.linear_check.write_text(json.dumps(checks, indent=1) + "\n")
        return 0

    result = {
        "moordyn_version": MOORDYN_VERSION,
        "segments": args.segments,
        "dt": dt,
        "sample_dt": SAMPLE_DT,
        "time_scheme": "RK4",
        "decimated_dt": args.decimated_dt,
        "params_file": None if args.params is None else str(args.params),
        "cable_density": density,
        "extraction_self_test_max_rel_error": accuracy,
        "cases": [],
    }
    diagnostics = []
    for mass in masses:
        for speed in args.speeds:
            log(f"case M = {mass:g} kg, V = {speed:g} m/s, {args.segments} segments, dtM = {dt:g}")
            case, diag = run_case(speed, mass, args.segments, dt, workdir, log,
                                  decay_time=args.decay_time, damped=not args.no_damped,
                                  settle_time=args.settle_time, families=args.families,
                                  given=given, decimated_dt=args.decimated_dt)
            result["cases"].append(case)
            diagnostics.append({"current_speed": speed, "buoy_mass": mass, **diag})
            result["cases"].sort(key=lambda c: (c["buoy_mass"], c["current_speed"]))
            args.output.write_text(json.dumps(result, indent=1, default=float) + "\n")
            args.diagnostics.write_text(json.dumps(diagnostics, indent=1, default=str) + "\n")
            log(f"    wall {case['wall_time_s']} s (settle + in-plane decay "
                f"{case['benchmark_wall_time_s']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
