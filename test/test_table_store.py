"""Speed tables kept between runs: SpeedTable.to_arrays/from_arrays and TableStore.

A kept table must answer bit for bit as the table that was built (its pieces are the
same numbers), be found only for the parameter set and code it was built with, survive
a damaged file (rebuilt, never used), and gather the pieces of several writers.
"""

from __future__ import annotations

import io
import os
from dataclasses import replace

import numpy as np
import pytest

from cable_buoy_ros.monitor.table_store import TableStore, table_key
from cable_buoy_ros.physics import AnalysisSettings, SpeedTable, SystemParameters
from cable_buoy_ros.physics.speed_table import MIN_WIDTH

TABLE1 = SystemParameters()
VT = AnalysisSettings(model="variable_tension")
# 60 m of cable under a weak buoy: the current lays it down at 0.8 m/s, and the table
# leaves the last sliver below that to the direct computation (uncertified pieces)
NEAR_LAYDOWN = replace(TABLE1, cable=replace(TABLE1.cable, length=60.0),
                       buoy=replace(TABLE1.buoy, volume=0.09))


def _through_npz(table: SpeedTable) -> SpeedTable:
    """``table`` written with numpy.savez and read back, as the store does."""
    buffer = io.BytesIO()
    np.savez(buffer, **table.to_arrays())
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as arrays:
        return SpeedTable.from_arrays(table.system, table.settings, arrays)


def _assert_same_answers(built: SpeedTable, kept: SpeedTable, speeds) -> int:
    answered = 0
    for speed in speeds:
        a, b = built.analyze(speed * 0.8, speed * 0.6), kept.analyze(speed * 0.8, speed * 0.6)
        assert (a is None) == (b is None), speed
        if a is None:
            continue
        answered += 1
        for name in ("in_plane_hz", "out_of_plane_hz", "in_plane_damping_ratio",
                     "out_of_plane_damping_ratio", "shape_enu", "anchor_load_enu",
                     "buoy_position_enu"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        for name in ("tension", "angle", "horizontal", "vertical"):
            np.testing.assert_array_equal(getattr(a.equilibrium, name),
                                          getattr(b.equilibrium, name), err_msg=name)
        assert a.closed_form == b.closed_form
        assert a.shedding == b.shedding
        if a.mode_shapes is not None:
            for x, y in zip(a.mode_shapes, b.mode_shapes, strict=True):
                np.testing.assert_array_equal(x, y)
    return answered


@pytest.mark.parametrize("system, settings, speeds", [
    (TABLE1, VT, [0.3, 1.1]),
    # two modes become overdamped on this piece: square-root pieces and their gaps
    (TABLE1, AnalysisSettings(model="full"), [0.29]),
    (NEAR_LAYDOWN, AnalysisSettings(model="taut", mode_count=4), [0.79]),
])
def test_a_table_kept_as_arrays_answers_bit_for_bit_as_built(system, settings, speeds):
    built = SpeedTable(system, settings)
    built.build(speeds)
    kept = _through_npz(built)
    assert kept.built_count == built.built_count == len(speeds)
    assert kept.base_pieces == built.base_pieces and kept.breakpoints == built.breakpoints
    assert kept.top_speed == built.top_speed
    assert kept.nbytes == built.nbytes and kept.uncertified_width == built.uncertified_width
    # the built pieces and some of their neighbours (not built: refused by both)
    grid = np.concatenate([np.linspace(*built.base_pieces[built.base_index(s)], 200)
                           for s in speeds] + [np.linspace(0.0, built.top_speed, 50)])
    answered = _assert_same_answers(built, kept, grid)
    assert answered >= 100 * len(speeds)
    if system is NEAR_LAYDOWN:       # the uncertified sliver is kept as such
        assert 0.0 < kept.uncertified_width <= 16 * MIN_WIDTH
    origins = [[p.origin for pieces in t._built.values() for p in pieces
                if getattr(p, "origin", None)] for t in (built, kept)]
    assert origins[0] == origins[1]
    assert len(set(origins[0])) == (2 if settings.model == "full" else 0)


def test_arrays_that_are_not_a_table_are_refused():
    built = SpeedTable(TABLE1, VT)
    built.build([0.5])
    arrays = built.to_arrays()
    for damage in ("domain", "pieces", "0.coefficients"):
        broken = {k: v for k, v in arrays.items() if k != damage}
        with pytest.raises(ValueError, match="table"):
            SpeedTable.from_arrays(TABLE1, VT, broken)
    misshapen = dict(arrays, **{"0.coefficients": arrays["0.coefficients"][:, :-1]})
    with pytest.raises(ValueError, match="misshapen"):
        SpeedTable.from_arrays(TABLE1, VT, misshapen)


def test_the_key_names_every_input_bit_for_bit():
    key = table_key(TABLE1, VT)
    assert key == table_key(SystemParameters(), AnalysisSettings(model="variable_tension"))
    length = TABLE1.cable.length
    nudged = replace(TABLE1, cable=replace(TABLE1.cable, length=np.nextafter(length, 50.0)))
    others = {table_key(nudged, VT), table_key(TABLE1, replace(VT, mode_count=7)),
              table_key(TABLE1, AnalysisSettings(model="full")),
              table_key(replace(TABLE1, gravity=9.80665), VT)}
    assert key not in others and len(others) == 4


def test_the_store_keeps_tables_and_gathers_the_pieces_of_several_writers(tmp_path):
    store = TableStore(tmp_path / "tables")            # made with its parents
    assert store.load(TABLE1, VT) is None               # nothing kept yet
    first, second = SpeedTable(TABLE1, VT), SpeedTable(TABLE1, VT)
    first.build([0.3])
    second.build([1.1])
    # currents met on pieces not built (TableOnDemand's count): the larger count is kept
    rare, other = first.base_index(2.0), first.base_index(2.4)
    first.currents_met = {rare: 30, second.base_index(1.1): 50}
    second.currents_met = {rare: 40, other: 7}
    path = store.save(first)
    assert path == store.path(TABLE1, VT) and path.is_file()
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    # another writer, which never saw the first's piece: the file keeps both
    store.save(second)
    kept = store.load(TABLE1, VT)
    assert kept.built_count == 2 and second.built_count == 2
    assert kept.currents_met == {rare: 40, other: 7}      # the built piece's count dropped
    _assert_same_answers(first, kept, np.linspace(0.25, 0.5, 50))
    assert kept.merge(first) == 0 and first.merge(kept) == 1     # taken once
    _assert_same_answers(second, first, np.linspace(1.0, 1.25, 50))
    # nothing new: the file is left alone
    before = path.stat().st_mtime_ns
    store.save(kept)
    assert path.stat().st_mtime_ns == before
    assert sorted(p.name for p in store.directory.iterdir()) == sorted([   # no partials
        path.name, path.with_suffix(".lock").name])
    assert store.problems == []
    with pytest.raises(ValueError, match="different"):
        kept.merge(SpeedTable(TABLE1, replace(VT, mode_count=7)))


def test_a_damaged_file_is_reported_and_replaced(tmp_path):
    store = TableStore(tmp_path)
    table = SpeedTable(TABLE1, VT)
    table.build([0.5])
    path = store.save(table)
    path.write_bytes(path.read_bytes()[:1000])         # cut short, as by a full disk
    assert store.load(TABLE1, VT) is None
    assert len(store.problems) == 1 and str(path) in store.problems[0]
    assert store.save(table) == path
    assert store.load(TABLE1, VT).built_count == 1


def test_whatever_is_at_a_tables_path_is_reported_and_replaced(tmp_path):
    store = TableStore(tmp_path)
    table = SpeedTable(TABLE1, VT)
    table.build([0.5])
    path = store.path(TABLE1, VT)
    np.save(path.with_suffix(""), np.zeros(3))          # a .npy where the .npz goes
    path.with_suffix(".npy").rename(path)
    assert store.load(TABLE1, VT) is None and "unreadable" in store.problems[-1]
    # a table of another domain (another machine's bisection of the levels): replaced
    other = SpeedTable.from_arrays(TABLE1, VT, dict(
        table.to_arrays(), domain=np.array([table.top_speed * (1 - 1e-15),
                                            *table.breakpoints])))
    assert store.save(other) == path
    assert store.save(table) == path and "different" in store.problems[-1]
    assert store.load(TABLE1, VT).top_speed == table.top_speed


def test_a_store_that_cannot_be_made_says_so(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OSError):
        TableStore(blocker / "tables")
