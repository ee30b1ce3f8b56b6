"""The fast path (physics.speed_table) against the direct computation it tabulates.

Thousands of random speeds over three models and three parameter sets, among
them speeds next to the laydown and inside the veering of the axial mode: every
published number within 1e-9 of the direct computation (relative, 1e-9 m for
positions), every shedding assessment identical, and the refusals counted.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from cable_buoy_ros.physics import (AnalysisSettings, InfeasibleSystemError, SystemParameters,
                                    analyze, modal_assurance)
from cable_buoy_ros.physics.speed_table import MIN_WIDTH, SpeedTable
from cable_buoy_ros.physics.viv import (ModeFrequencies, SheddingSource, screen_vortex_shedding,
                                        screen_with_margin)

TABLE1 = SystemParameters()
# 60 m of the Table 1 cable under a buoy with R_w = 1.2: the current lays it down at 0.8 m/s
# (with R_w = 5, as Table 1, the anchor angle stays positive up to 10 m/s)
NEAR_LAYDOWN = replace(TABLE1, cable=replace(TABLE1.cable, length=60.0),
                       buoy=replace(TABLE1.buoy, volume=0.09))

ASSESSMENT_FIELDS = ("source", "direction", "mode_family", "band_modes", "nearest_mode",
                     "classification")
ASSESSMENT_NUMBERS = ("shedding_hz", "excitation_hz", "flow_speed", "nearest_hz",
                      "frequency_ratio", "reduced_velocity")


def _relative(fast, direct, floor=0.0):
    fast, direct = np.asarray(fast, float), np.asarray(direct, float)
    same_nan = np.isnan(fast) == np.isnan(direct)
    assert same_nan.all()
    keep = ~np.isnan(direct)
    if not keep.any():
        return 0.0
    return float(np.max(np.abs(fast[keep] - direct[keep])
                        / np.maximum(np.abs(direct[keep]), floor)))


def _errors(fast, direct) -> dict[str, float]:
    """Worst error of each published group (relative; metres for positions)."""
    fe, de = fast.equilibrium, direct.equilibrium
    errors = {
        "tension": _relative(fe.tension, de.tension),
        "angle": _relative(fe.angle, de.angle, 1.0),
        "curvature": _relative(fe.curvature, de.curvature, 1e-6 * np.abs(de.curvature).max()),
        "positions [m]": float(max(np.abs(fast.shape_enu - direct.shape_enu).max(),
                                   np.abs(fast.buoy_position_inextensible
                                          - direct.buoy_position_inextensible).max())),
        "anchor load": _relative(fast.anchor_load_enu, direct.anchor_load_enu,
                                 np.abs(direct.anchor_load_enu).max()),
        "closed form": max(abs(fast.closed_form.angle_deviation
                               - direct.closed_form.angle_deviation),
                           abs(fast.closed_form.tension_deviation
                               - direct.closed_form.tension_deviation)),
        "modal": max(_relative(getattr(fast.modal, name), getattr(direct.modal, name))
                     for name in ("tension", "lambda_squared", "strain", "frequency_scale")),
        "out-of-plane hz": _relative(fast.out_of_plane_hz, direct.out_of_plane_hz),
        "in-plane hz": _relative(fast.in_plane_hz, direct.in_plane_hz),
        "damping": max(
            _relative(fast.in_plane_damping_ratio, direct.in_plane_damping_ratio, 1e-6),
            _relative(fast.out_of_plane_damping_ratio, direct.out_of_plane_damping_ratio,
                      1e-6)),
        "screen numbers": max(_relative([getattr(a, name) for name in ASSESSMENT_NUMBERS],
                                        [getattr(b, name) for name in ASSESSMENT_NUMBERS], 1e-6)
                              for a, b in zip(fast.shedding, direct.shedding)),
    }
    assert fast.closed_form.valid == direct.closed_form.valid
    for a, b in zip(fast.shedding, direct.shedding, strict=True):
        assert [getattr(a, name) for name in ASSESSMENT_FIELDS] == \
            [getattr(b, name) for name in ASSESSMENT_FIELDS]
    if direct.mode_shapes is not None:
        # the shapes serve the modal assurance criterion, which is blind to their sign
        errors["shapes: 1 - MAC"] = max(float(np.max(1.0 - np.diag(modal_assurance(f, d))))
                                        for f, d in zip(fast.mode_shapes, direct.mode_shapes))
    return errors


_TABLES: dict = {}    # one table per system and settings for the module: built once


def _compare(system, settings, speeds, seed):
    table = _TABLES.get((system, settings))
    if table is None:
        table = _TABLES[system, settings] = SpeedTable(system, settings)
    table.build(speeds)
    rng = np.random.default_rng(seed)
    worst: dict[str, float] = {}
    answered, refused = 0, []
    for speed in speeds:
        heading = rng.uniform(-math.pi, math.pi)
        east, north = speed * math.cos(heading), speed * math.sin(heading)
        fast = table.analyze(east, north)
        try:
            direct = analyze(system, east, north, settings)
        except InfeasibleSystemError:
            assert fast is None, "the fast path answered past the laydown"
            continue
        if fast is None:
            refused.append(speed)
            continue
        answered += 1
        for name, error in _errors(fast, direct).items():
            worst[name] = max(worst.get(name, 0.0), error)
    for name, error in worst.items():
        assert error <= 1e-9, (name, error)
    return table, answered, refused, worst


@pytest.mark.parametrize("model, count, top", [("taut", 1000, 2.5),
                                               ("variable_tension", 700, 2.5),
                                               ("full", 120, 1.0)])
def test_fast_path_equals_the_direct_computation_on_random_speeds(model, count, top):
    # 12 modes: the veering of in-plane modes 11 and 12 is published (and the full model's
    # table is shared with the veering test)
    settings = AnalysisSettings(model=model, mode_count=12)
    speeds = np.random.default_rng(7).uniform(0.0, top, count)
    table, answered, refused, worst = _compare(TABLE1, settings, speeds, seed=8)
    # refused: at band edges and ties, and where pieces are not certified
    assert len(refused) <= 0.05 * count, (len(refused), worst)
    assert answered + len(refused) == count
    assert table.nbytes < 8_000_000


@pytest.mark.parametrize("model, below", [("taut", 0.3), ("variable_tension", 0.3),
                                          ("full", 0.05)])   # full: the top piece alone
def test_fast_path_next_to_the_laydown(model, below):
    settings = AnalysisSettings(model=model, mode_count=4)
    table = SpeedTable(NEAR_LAYDOWN, settings)
    laydown = table.top_speed
    assert 0.5 < laydown < 2.5
    with pytest.raises(InfeasibleSystemError):
        analyze(NEAR_LAYDOWN, laydown * (1.0 + 1e-6), 0.0, settings)
    analyze(NEAR_LAYDOWN, laydown, 0.0, settings)
    speeds = np.concatenate([laydown * (1.0 - np.geomspace(1e-10, below, 150)),
                             laydown * (1.0 + np.geomspace(1e-10, 1e-3, 20))])
    table, answered, refused, _ = _compare(NEAR_LAYDOWN, settings, speeds, seed=9)
    assert answered >= 20
    # what the table leaves to the direct computation is next to the laydown, and narrow
    # (the relative angle deviation of the closed form grows without bound there)
    assert table.uncertified_width <= 16 * MIN_WIDTH
    assert min(refused) >= laydown - 16 * MIN_WIDTH


def test_fast_path_through_the_veering_of_the_axial_mode():
    """In-plane modes 11 and 12 veer near 0.8 m/s (test_physics_full)."""
    settings = AnalysisSettings(model="full", mode_count=12)
    speeds = np.random.default_rng(10).uniform(0.7, 0.95, 200)
    _, answered, refused, _ = _compare(TABLE1, settings, speeds, seed=11)
    assert answered >= 170, len(refused)


def test_fast_path_through_critical_damping():
    """The full model's damping ratio of a mode jumps where the mode becomes overdamped
    (the definition changes from a complex pair's to a real root's) and where an
    overdamped mode's real roots exchange their match to it.  The table splits there
    (located by bisection to a few ulp), follows the overdamped side in sqrt(|V - V_c|)
    (its roots separate as that), and leaves only 1e-9 either side to the direct
    computation: everything else answers within 1e-9, with the same verdicts."""
    from cable_buoy_ros.physics.speed_table import CRITICAL_GAP, _Piece, _Uncertified

    settings = AnalysisSettings(model="full")
    table = SpeedTable(TABLE1, settings)
    # Table 1: two modes become overdamped at 0.2848 and 0.2934 m/s; in-plane mode 2's
    # real roots exchange at 0.8305 m/s, and mode 4 becomes overdamped at 0.9232 m/s (the
    # lumped chain's coalescences within 5e-6: test_physics_full)
    indices = [table.base_index(0.29), table.base_index(0.85)]
    table.build([0.29, 0.85])
    pieces = [piece for index in indices for piece in table._built[index]]
    origins = sorted({p.origin for p in pieces if isinstance(p, _Piece) and p.origin})
    gaps = [(p.lower, p.upper) for p in pieces if isinstance(p, _Uncertified)]
    assert len(origins) == 3 and len(gaps) == 4, (origins, gaps)
    for low, high in gaps:                      # all that is left to the direct computation
        assert high - low <= 2.5 * CRITICAL_GAP * high
    middles = [0.5 * (low + high) for low, high in gaps]
    for origin in origins:
        assert any(abs(origin - middle) <= CRITICAL_GAP * origin for middle in middles)
    ratios = [analyze(TABLE1, speed, 0.0, settings).in_plane_damping_ratio
              for speed in (middles[0] * (1 - 1e-6), middles[0] * (1 + 1e-6))]
    assert np.any((ratios[0] < 1.0) & (ratios[1] >= 1.0))      # a crossing, upwards
    steps = np.geomspace(2 * CRITICAL_GAP, 1e-2, 12)
    speeds = [middle * (1.0 + sign * step) for middle in middles for sign in (-1, 1)
              for step in steps]
    rng = np.random.default_rng(11)
    speeds += [float(v) for index in indices
               for v in rng.uniform(*table.base_pieces[index], 25)]
    worst, refused = {}, []
    for speed in speeds:
        fast, direct = table.analyze(speed, 0.0), analyze(TABLE1, speed, 0.0, settings)
        if fast is None:
            refused.append(speed)
            continue
        for name, error in _errors(fast, direct).items():
            worst[name] = max(worst.get(name, 0.0), error)
    assert max(worst.values()) <= 1e-9, worst
    # declined only near band edges (the margins of the screen), never around the steps
    assert len(refused) <= 0.05 * len(speeds), refused


@pytest.mark.parametrize("changes, low, high, gaps", [
    # buoy 80 kg: a mode becomes overdamped at 1.0717 m/s and out-of-plane mode 3 at
    # 1.0779 m/s, inside the first one's square-root piece
    ({"buoy.mass": 80.0}, 1.070, 1.085, 2),
    # Table 1: in-plane mode 5's real roots exchange at 1.3504 m/s, a step of 2e-3 while
    # mode 1's ratio drifts by more over the piece (first differences follow the drift)
    ({}, 1.3452, 1.3520, 1),
    # a neutrally buoyant cable: in-plane mode 1's match switches from a complex pair
    # (ratio 0.967) to a real root (1.089) at 0.3004 m/s; the pieces next to it certify
    # at 1.6e-3 and 8e-4 m/s wide (a MIN_WIDTH of 1/256 m/s left 6.4e-3 m/s direct)
    ({"cable.density": TABLE1.water_density}, 0.2970, 0.3040, 1),
], ids=["second-crossing", "step-under-drift", "neutral-cable-jump"])
def test_fast_path_through_a_second_crossing_and_a_step_with_drift(changes, low, high,
                                                                    gaps):
    """Where a square-root piece meets another critical speed, a step of a damping ratio
    hides under the others' drift, or a ratio jumps where the match of its mode switches,
    the table still splits within 1e-9 of it (each sliver at most 2.5 CRITICAL_GAP wide,
    none left over MIN_WIDTH), and everything else answers within 1e-9 with the same
    verdicts."""
    from cable_buoy_ros.physics import speed_table, system_from_mapping
    from cable_buoy_ros.physics.speed_table import CRITICAL_GAP, _Piece, _Uncertified

    system = system_from_mapping(changes, base=TABLE1)
    settings = AnalysisSettings(model="full")
    pieces = speed_table._certified_pieces(system, settings, low, high)
    slivers = [(p.lower, p.upper) for p in pieces if isinstance(p, _Uncertified)]
    assert len(slivers) == gaps, slivers
    for lower, upper in slivers:
        assert upper - lower <= 2.5 * CRITICAL_GAP * upper
    assert pieces[0].lower == low and pieces[-1].upper == high
    assert all(a.upper == b.lower for a, b in zip(pieces, pieces[1:]))     # no hole
    middles = [0.5 * (lower + upper) for lower, upper in slivers]
    rng = np.random.default_rng(5)
    speeds = [middle * (1.0 + sign * step) for middle in middles for sign in (-1, 1)
              for step in np.geomspace(2 * CRITICAL_GAP, 1e-3, 6)]
    speeds += rng.uniform(low, high, 12).tolist()
    worst, refused = {}, []
    for speed in speeds:
        piece = next(p for p in pieces if p.lower <= speed < p.upper)
        assert isinstance(piece, _Piece), speed
        fast = speed_table._evaluate(system, settings, piece, speed, 0.0, speed)
        if fast is None:
            refused.append(speed)
            continue
        direct = analyze(system, speed, 0.0, settings)
        for name, error in _errors(fast, direct).items():
            worst[name] = max(worst.get(name, 0.0), error)
        assert [a.classification for a in fast.shedding] == \
            [a.classification for a in direct.shedding]
    assert max(worst.values()) <= 1e-9, worst
    assert len(refused) <= 2, refused


def test_a_crossing_in_a_piece_narrower_than_the_guard_is_left_direct(monkeypatch):
    """A piece narrower than CROSSING_MIN_WIDTH whose nodes cross critical damping is left
    to the direct computation on its one failed fit, not split after a bisection: a ratio
    that touches 1 cannot cascade into splits."""
    from cable_buoy_ros.physics import speed_table
    from cable_buoy_ros.physics.speed_table import CROSSING_MIN_WIDTH, NODES, _Uncertified

    system = replace(TABLE1, buoy=replace(TABLE1.buoy, mass=80.0))
    settings = AnalysisSettings(model="full")
    crossing = speed_table._fit(system, settings, 1.0716, 1.0718)  # overdamped at 1.0717
    assert isinstance(crossing, speed_table._Crossing)
    critical = speed_table._critical_speed(system, settings, crossing)
    sample, samples = speed_table._sample, []
    monkeypatch.setattr(speed_table, "_sample", lambda *args, **kwargs:
                        samples.append(args[2]) or sample(*args, **kwargs))
    half = 0.4 * CROSSING_MIN_WIDTH * critical
    pieces = speed_table._certified_pieces(system, settings, critical - half, critical + half)
    assert [(type(p), p.lower, p.upper) for p in pieces] == [
        (_Uncertified, critical - half, critical + half)]
    assert len(samples) == NODES
    # just wider than the guard, the piece is split at the crossing as any other
    samples.clear()
    pieces = speed_table._certified_pieces(system, settings, critical - 3 * half,
                                           critical + 3 * half)
    gaps = [p for p in pieces if isinstance(p, _Uncertified)]
    assert len(gaps) == 1 and gaps[0].lower < critical < gaps[0].upper
    assert len(samples) > 2 * NODES


def test_a_table_built_by_worker_processes_is_the_one_built_here():
    """SpeedTable's ``workers``: the full model's pieces through two critical speeds (square
    root pieces, rounding probes) computed by a pool of two spawned processes, one BLAS
    thread each as here, are those this process computes, bit for bit."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from cable_buoy_ros.monitor.threads import limit_blas_threads
    from cable_buoy_ros.physics import speed_table

    system = replace(TABLE1, buoy=replace(TABLE1.buoy, mass=80.0))
    settings = AnalysisSettings(model="full")
    with limit_blas_threads(1):
        here = speed_table._certified_pieces(system, settings, 1.070, 1.085)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"),
                             initializer=limit_blas_threads, initargs=(1,)) as pool:
        there = speed_table._certified_pieces(system, settings, 1.070, 1.085,
                                              workers=pool.map)
    assert sum(getattr(p, "origin", None) is not None for p in here) >= 2
    assert [(type(p), p.lower, p.upper, getattr(p, "origin", None)) for p in here] == \
        [(type(p), p.lower, p.upper, getattr(p, "origin", None)) for p in there]
    for a, b in zip(here, there):
        if isinstance(a, speed_table._Piece):
            assert np.array_equal(a.coefficients, b.coefficients)
            assert a.margin == b.margin


def _with_in_plane_hz(sample, change):
    from cable_buoy_ros.physics import speed_table
    return speed_table._Sample(sample.speed, sample.equilibrium, sample.modal,
                               sample.deviations, sample.sources,
                               (change(sample.hz[0]), sample.hz[1]), sample.damping,
                               sample.shapes)


def _probed_fit(monkeypatch, low, high, at_probes=None):
    """_fit of [low, high] (variable_tension) with its in-plane frequencies off by 1e-8 at
    the check points and their probes (a miss BUILD_TOLERANCE does not allow and rounding
    could explain, so the piece probes; the probes then show it is none), or
    ``at_probes`` applied at the probes instead."""
    from cable_buoy_ros.physics import speed_table
    settings = AnalysisSettings(model="variable_tension")
    nodes = set(speed_table._speeds(low, high, speed_table._NODE_X).tolist())
    checks = set(speed_table._speeds(low, high, speed_table.CHECK_POINTS).tolist())
    sample, probed = speed_table._sample, []

    def observed(system, settings, speed, count, needed):
        result = sample(system, settings, speed, count, needed)
        off = _with_in_plane_hz(result, lambda hz: hz * (1.0 + 1e-8))
        if speed in checks:
            return off
        if speed not in nodes:
            probed.append(speed)
            return at_probes(result) if at_probes else off
        return result

    monkeypatch.setattr(speed_table, "_sample", observed)
    return speed_table._fit(TABLE1, settings, low, high), probed


def test_rounding_probes_stay_inside_the_table(monkeypatch):
    """The top piece ends at 10 m/s, the largest current: its probes step inwards."""
    table = SpeedTable(TABLE1, AnalysisSettings(model="variable_tension"))
    assert table.top_speed == 10.0
    low, high = table.base_pieces[-1]
    _, probed = _probed_fit(monkeypatch, low, high)
    assert len(probed) == 5 and low < min(probed) and max(probed) < high


def test_a_nan_at_a_rounding_probe_fails_the_piece(monkeypatch):
    """Probes that agree with the check points show the 1e-8 is no rounding: the piece
    fails; NaN probes must not let it pass either (NaN compares false with every
    tolerance)."""
    for at_probes in (None, lambda sample: _with_in_plane_hz(sample, lambda hz: hz * np.nan)):
        piece, probed = _probed_fit(monkeypatch, 0.5, 0.75, at_probes)
        assert len(probed) == 5 and piece is None


def test_a_table_answers_the_same_however_it_was_built():
    settings = AnalysisSettings(model="variable_tension")
    forward, backward = SpeedTable(TABLE1, settings), SpeedTable(TABLE1, settings)
    speeds = [0.3, 0.9, 1.6]
    forward.build(speeds)
    backward.build(speeds[::-1])
    for speed in np.linspace(0.26, 1.7, 40):
        a, b = forward.analyze(speed, 0.1), backward.analyze(speed, 0.1)
        assert (a is None) == (b is None)
        if a is not None:
            np.testing.assert_array_equal(a.in_plane_hz, b.in_plane_hz)
            np.testing.assert_array_equal(a.equilibrium.vertical, b.equilibrium.vertical)
    # not built: refused (the caller computes directly)
    assert SpeedTable(TABLE1, settings).analyze(1.0, 0.0) is None


def test_analyze_batch_takes_the_fast_path_where_it_pays(monkeypatch):
    """PIECE_AFTER currents in one piece build it and it answers them; two elsewhere, and a
    batch of fewer than PIECE_AFTER currents in all, are analysed directly."""
    from cable_buoy_ros.physics import PIECE_AFTER, TableOnDemand, analyze_batch
    from cable_buoy_ros.physics import analysis
    settings = AnalysisSettings(model="variable_tension")
    direct_calls = []
    direct = analysis.analyze

    def counted(*args):
        direct_calls.append(args[1:3])
        return direct(*args)

    monkeypatch.setattr(analysis, "analyze", counted)
    rng = np.random.default_rng(13)
    busy = rng.uniform(0.55, 0.7, PIECE_AFTER + 30).tolist()
    east = busy + [1.6, 1.61]
    results = analyze_batch(TABLE1, east, [0.02] * len(east), settings)
    monkeypatch.setattr(analysis, "analyze", direct)
    # the piece is built when its PIECE_AFTER-th current is counted: the batch's currents
    # are all counted before any is answered, so the fast path answers all the busy ones
    # it certifies, and the rare two go direct
    assert (1.6, 0.02) in direct_calls and (1.61, 0.02) in direct_calls
    assert len(direct_calls) <= 2 + (PIECE_AFTER + 30) // 10
    for e, result in zip(east, results):
        reference = direct(TABLE1, e, 0.02, settings)
        assert _relative(result.in_plane_hz, reference.in_plane_hz) <= 1e-9
        assert [a.classification for a in result.shedding] == \
            [a.classification for a in reference.shedding]
    # the rule itself, fed across batches: the table starts with the PIECE_AFTER-th
    # current, a piece is built once PIECE_AFTER of those counted since fall in it
    demand = TableOnDemand(TABLE1, settings)
    assert demand.demand([0.6] * (PIECE_AFTER - 1)) is None
    table = demand.demand([0.6])
    assert table is not None and table.built_count == 0
    assert demand.demand([0.6] * (PIECE_AFTER - 2) + [1.6]).built_count == 0
    assert demand.demand([0.6]).built_count == 1 and table.is_built(table.base_index(0.6))
    assert TableOnDemand(TABLE1, AnalysisSettings(model="taut")).demand([0.6] * 500) is None


def test_screen_of_one_current_equals_the_array_screen():
    """screen_vortex_shedding takes one current by bisection and many with arrays: the same
    floating-point tests, so the same results, also at exact band edges and ties."""
    rng = np.random.default_rng(12)
    band = 0.2
    for trial in range(300):
        modes = np.arange(1, 41)
        hz = np.sort(rng.uniform(0.0, 10.0, 40))
        shedding = rng.uniform(0.0, 5.0, 2)
        if trial % 3 == 0:                         # an excitation exactly at a band edge
            shedding[0] = hz[rng.integers(40)] / (1.0 + band)
        if trial % 5 == 0:                         # a tie between two modes
            shedding[1] = 0.5 * (hz[10] + hz[11]) / 2.0
        if trial % 7 == 0:
            shedding[:] = 0.0
        sources = tuple(SheddingSource(name, 0.5, 1.0, float(value))
                        for name, value in zip(("cable", "buoy"), shedding))
        batch = tuple(SheddingSource(s.source, s.diameter, np.array([s.flow_speed] * 2),
                                     np.array([s.shedding_hz] * 2)) for s in sources)
        one = screen_vortex_shedding(sources, band, ModeFrequencies(modes, hz),
                                     ModeFrequencies(modes, hz[::-1].copy()[::-1]))
        rows = screen_vortex_shedding(batch, band, ModeFrequencies(modes, np.tile(hz, (2, 1))),
                                      ModeFrequencies(modes, np.tile(hz, (2, 1))))
        assert one == rows[0] == rows[1]
        assessments, margin = screen_with_margin(sources, band, ModeFrequencies(modes, hz),
                                                 ModeFrequencies(modes, hz))
        assert assessments == one
        if trial % 7 and trial % 3 == 0:
            assert margin < 1e-15
