"""A fleet: namespaced monitors over real DDS, each answering and reporting for its mooring."""

from __future__ import annotations

import numpy as np

from conftest import REPO, MonitorIO, level_of, values_of
from cable_buoy_ros.physics import analyze
from cable_buoy_ros.tools.cli import load_model

FLEET = REPO / "config" / "fleet"
S = 1_000_000_000


def test_fleet_params_files_are_valid_and_different_moorings():
    systems = [load_model(FLEET / f"mooring_{k}.yaml")[0] for k in "abc"]
    assert len({s.cable for s in systems}) == 3 and len({s.buoy for s in systems}) == 3
    assert systems[1].cable_weight_fraction < 0      # mooring B's Dyneema rope floats


def test_two_namespaced_monitors_answer_for_their_own_mooring(ros, launch_node):
    io = {k: MonitorIO(ros, f"/mooring_{k}") for k in "ab"}
    for k in "ab":
        launch_node("-r", f"__ns:=/mooring_{k}", "--params-file",
                    str(FLEET / f"mooring_{k}.yaml"), "-p", "fast_path:=false",
                    node=f"mooring_{k}/mooring_monitor")
    for k, stamp in (("a", 10 * S), ("b", 20 * S)):
        io[k].send_current(0.8, 0.3, stamp)
        outputs = io[k].wait_outputs(stamp)
        system, settings = load_model(FLEET / f"mooring_{k}.yaml")
        expected = analyze(system, 0.8, 0.3, settings)
        np.testing.assert_allclose(outputs["in_plane"].data, expected.in_plane_hz, rtol=1e-12)
        assert outputs["cable_shape"].header.frame_id == f"mooring_{k}/anchor"
        status = io[k].wait_analysis_status(stamp)
        assert status.name == f"/mooring_{k}/mooring_monitor: cable-buoy analysis"
        assert status.hardware_id == f"mooring_{k}"
        assert level_of(status) < 2
    # each monitor only analysed its own current
    assert len(io["a"].inbox["equilibrium"]) == len(io["b"].inbox["equilibrium"]) == 1

    # an ERROR on B leaves A as it was
    io["b"].send_parameters("{cable.length: -1.0}")
    error = io["b"].wait_status(lambda s: level_of(s) == 2, 10, "mooring B's ERROR")
    assert "cable.length" in error.message
    io["a"].send_current(0.9, 0.3, 30 * S)
    status = io["a"].wait_analysis_status(30 * S)
    assert level_of(status) < 2 and values_of(status)["last parameter error"] == "none"
    assert all(level_of(s) != 2 for s in io["a"].statuses())   # STALE before its first current
