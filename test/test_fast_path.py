"""FastPathAnalyzer: the node's analysis, answered from a table prepared on the side."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from cable_buoy_ros.monitor.fast_path import NEIGHBOURS, FastPathAnalyzer
from cable_buoy_ros.physics import (AnalysisSettings, InfeasibleSystemError, SpeedTable,
                                    SystemParameters, analyze, system_from_mapping)

TABLE1 = SystemParameters()
TAUT = AnalysisSettings(model="taut")


def test_direct_until_prepared_then_fast_and_equal():
    analyzer = FastPathAnalyzer()
    assert not analyzer.wait_for_work(timeout=0.0)          # nothing asked yet
    first = analyzer(TABLE1, 0.6, 0.2, TAUT)
    assert analyzer.direct_answers == 1 and analyzer.fast_answers == 0
    assert analyzer.status_values()[0] == ("fast path pieces", "none")
    # the speed asked for is wanted: its piece and NEIGHBOURS either side get built
    assert analyzer.wait_for_work(timeout=0.0)
    built = 0
    while analyzer.prepare_step():
        built += 1
    assert built == 2 * NEIGHBOURS + 1
    assert not analyzer.wait_for_work(timeout=0.0)          # covered: the thread may sleep
    again = analyzer(TABLE1, 0.6, 0.2, TAUT)
    assert analyzer.fast_answers == 1
    np.testing.assert_allclose(again.in_plane_hz, first.in_plane_hz, rtol=1e-9)
    np.testing.assert_allclose(again.equilibrium.vertical, first.equilibrium.vertical,
                               rtol=0, atol=1e-9)
    assert [a.classification for a in again.shedding] == \
        [a.classification for a in first.shedding]
    values = dict(analyzer.status_values())
    pieces, answers = values["fast path pieces"], values["fast path answers"]
    assert values["fast path tables kept in"] == "no"
    assert pieces.startswith(f"{2 * NEIGHBOURS + 1} of ") and answers == "1/2"
    assert not pieces.endswith("preparing")
    # what the node answers at once: the table's answer, or None where only direct can
    assert analyzer.from_table(TABLE1, 0.6, 0.2, TAUT).in_plane_hz.tolist() == \
        again.in_plane_hz.tolist()
    assert analyzer.fast_answers == 2
    assert analyzer.from_table(TABLE1, 2.4, 0.0, TAUT) is None           # piece not built
    assert analyzer.from_table(TABLE1, 0.6, 0.2, AnalysisSettings(model="taut", mode_count=4)) \
        is None                                                          # other settings
    analyzer(TABLE1, 2.4, 0.0, TAUT)                  # uncovered: wanted, being prepared
    assert dict(analyzer.status_values())["fast path pieces"].endswith(", preparing")
    analyzer.enabled = False
    assert analyzer.from_table(TABLE1, 0.6, 0.2, TAUT) is None


def test_a_parameter_change_drops_the_table():
    analyzer = FastPathAnalyzer()
    analyzer(TABLE1, 0.6, 0.0, TAUT)
    while analyzer.prepare_step():
        pass
    old = analyzer.table
    longer = system_from_mapping({"cable.length": 45.0})
    result = analyzer(longer, 0.6, 0.0, TAUT)       # direct: the table is for the old cable
    np.testing.assert_array_equal(result.in_plane_hz,
                                  analyze(longer, 0.6, 0.0, TAUT).in_plane_hz)
    assert analyzer.prepare_step()
    assert analyzer.table is not old and analyzer.table.system == longer
    assert analyzer.status_values()[0][1].startswith("1 of ")


def test_an_infeasible_parameter_set_is_not_prepared():
    analyzer = FastPathAnalyzer()
    heavy = system_from_mapping({"buoy.volume": 0.01})
    with pytest.raises(InfeasibleSystemError):
        analyzer(heavy, 0.5, 0.0, TAUT)      # the direct computation reports it
    assert not analyzer.prepare_step()
    assert not analyzer.wait_for_work(timeout=0.0)
    assert analyzer.status_values()[0] == ("fast path pieces",
                                           "not prepared: no taut equilibrium")


def test_a_table_that_fails_to_build_leaves_the_answers_direct(monkeypatch):
    def fail(self, index):
        raise FloatingPointError("overflow in a sample")

    monkeypatch.setattr(SpeedTable, "build_piece", fail)
    analyzer = FastPathAnalyzer()
    first = analyzer(TABLE1, 0.6, 0.0, TAUT)
    assert not analyzer.prepare_step()
    assert not analyzer.wait_for_work(timeout=0.0)       # not tried again
    assert analyzer.status_values()[0] == (
        "fast path pieces", "not prepared: FloatingPointError: overflow in a sample")
    again = analyzer(TABLE1, 0.6, 0.0, TAUT)
    np.testing.assert_array_equal(again.in_plane_hz, first.in_plane_hz)
    assert analyzer.direct_answers == 2


def test_the_answers_go_on_while_another_thread_prepares():
    analyzer = FastPathAnalyzer()
    settings = AnalysisSettings(model="variable_tension")
    stop = threading.Event()

    def prepare():
        while not stop.is_set():
            if analyzer.wait_for_work(timeout=0.05):
                analyzer.prepare_step()

    thread = threading.Thread(target=prepare)
    thread.start()
    try:
        for speed in np.linspace(0.3, 0.9, 60):
            result = analyzer(TABLE1, float(speed), 0.0, settings)
            np.testing.assert_allclose(
                result.in_plane_hz, analyze(TABLE1, float(speed), 0.0, settings).in_plane_hz,
                rtol=1e-9)
    finally:
        stop.set()
        thread.join()
    assert analyzer.direct_answers + analyzer.fast_answers == 60


def test_a_kept_table_is_loaded_instead_of_built(tmp_path, monkeypatch):
    """With ``table_store`` every piece built is kept; a new analyzer (a restarted node)
    loads them in one step, builds nothing, and answers from them as the first did."""
    first = FastPathAnalyzer()
    first.table_store = str(tmp_path / "tables")
    first(TABLE1, 0.6, 0.2, TAUT)
    while first.prepare_step():
        pass
    assert len(list((tmp_path / "tables").glob("*.npz"))) == 1
    assert dict(first.status_values())["fast path tables kept in"] == str(tmp_path / "tables")
    built = []
    monkeypatch.setattr(SpeedTable, "build_piece",
                        lambda table, index: built.append(index))   # must not be called
    again = FastPathAnalyzer()
    again.table_store = str(tmp_path / "tables")
    again(TABLE1, 0.6, 0.2, TAUT)                # direct: the node has not loaded it yet
    assert not again.prepare_step() and built == []      # loaded, nothing left to build
    assert not again.wait_for_work(timeout=0.0)
    assert again.table.built_count == first.table.built_count == 2 * NEIGHBOURS + 1
    for east in np.linspace(0.3, 0.9, 25):
        a, b = first.from_table(TABLE1, east, 0.2, TAUT), again.from_table(TABLE1, east, 0.2, TAUT)
        assert (a is None) == (b is None)
        if a is not None:
            assert a.in_plane_hz.tolist() == b.in_plane_hz.tolist()
            assert a.shedding == b.shedding


@pytest.mark.parametrize("store, reason", [
    ("{tmp}/file/tables", "Not a directory"),
    # Path.expanduser raises RuntimeError here, which once ended the preparing thread
    ("~no_such_user_of_cable_buoy/tables", "Could not determine home directory"),
], ids=["under-a-file", "unknown-user"])
def test_a_table_store_that_cannot_be_made_leaves_the_fast_path_working(tmp_path, store,
                                                                         reason):
    (tmp_path / "file").write_text("")
    analyzer = FastPathAnalyzer()
    analyzer.table_store = store.format(tmp=tmp_path)
    analyzer(TABLE1, 0.6, 0.2, TAUT)
    while analyzer.prepare_step():
        pass
    assert analyzer.from_table(TABLE1, 0.6, 0.2, TAUT) is not None
    kept = dict(analyzer.status_values())["fast path tables kept in"]
    assert kept.startswith("no: cannot create the directory") and reason in kept, kept


def test_cancel_stops_the_preparation_between_two_direct_computations():
    """The node's shutdown: cancel() stops a table being built before its next direct
    computation (a 200-mode sample takes a large share of a second; a piece, 21 of them),
    counts as no failure, and nothing is prepared after it."""
    settings = AnalysisSettings(model="full", mode_count=200)
    analyzer = FastPathAnalyzer()
    started = time.perf_counter()
    analyzer(TABLE1, 1.0, 0.0, settings)                   # direct, and wanted
    sample = time.perf_counter() - started
    thread = threading.Thread(target=analyzer.prepare_step)
    thread.start()
    time.sleep(3 * sample)                                  # a few samples into the build
    assert thread.is_alive()                                # far from one piece
    cancelled = time.perf_counter()
    analyzer.cancel()
    thread.join(timeout=60)
    stopped = time.perf_counter() - cancelled
    print(f"\none sample {sample:.2f} s; stopped {stopped:.2f} s after cancel")
    assert not thread.is_alive() and stopped < 2 * sample + 0.5
    table = analyzer.table
    assert table is None or table.built_count == 0
    assert "not prepared" not in analyzer.status_values()[0][1]
    assert not analyzer.prepare_step()                      # for good
