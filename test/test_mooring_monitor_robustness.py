"""In-range inputs that once killed or stalled the node, one process-level test per input.

Each row of the report that asked for this: a neutrally buoyant cable, on the topic and at
start-up; a massless buoy with the default model; a buoyant rope; the maximum mode count
(the node stays responsive while it computes); a params-file typo and an integral float,
which the node and the CLI accept or reject alike.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pytest

from conftest import PARAMS_FILE, REPO, level_of
from cable_buoy_ros.monitor.cdr import equilibrium_from_message

S = 1_000_000_000


def _analysed(monitor_io, stamp_ns):
    outputs = monitor_io.wait_outputs(stamp_ns, timeout=30)
    return equilibrium_from_message(outputs["equilibrium"]), outputs


@pytest.mark.parametrize("text, check", [
    ("{cable.density: 1025.0}", lambda eq: eq["cable_weight_fraction"] == 0.0
     and math.isinf(eq["weight_ratio"])),
    ("{cable.density: 970.0}", lambda eq: eq["cable_weight_fraction"] < 0
     and eq["tension_anchor"] > eq["tension_buoy"]),
    ("{buoy.mass: 0.0, buoy.added_mass_coefficient: 0.0}",
     lambda eq: eq["mass_ratio"] == 0.0),
], ids=["neutral-cable", "buoyant-rope", "massless-buoy"])
def test_in_range_buoy_parameters_are_analysed(monitor_io, launch_node, text, check):
    node = launch_node()
    monitor_io.send_current(0.6, 0.0, 1 * S)
    _analysed(monitor_io, 1 * S)
    count = monitor_io.count()
    monitor_io.send_parameters(text)
    monitor_io.wait_outputs(1 * S, timeout=30, newer_than=count)
    values = equilibrium_from_message(monitor_io.inbox["equilibrium"].latest)
    assert check(values), values
    monitor_io.send_current(1.2, 0.0, 2 * S)
    values, _ = _analysed(monitor_io, 2 * S)
    assert check(values), values
    assert node.running()
    status = monitor_io.wait_analysis_status(2 * S)
    assert level_of(status) < 2, status.message


def test_neutrally_buoyant_cable_at_start_up(monitor_io, launch_node):
    node = launch_node(params={"cable.density": 1025.0})
    monitor_io.send_current(0.5, 0.0, 1 * S)
    values, _ = _analysed(monitor_io, 1 * S)
    assert values["cable_weight_fraction"] == 0.0 and node.running()


def test_the_maximum_mode_count_does_not_stall_the_node(ros, monitor_io, launch_node):
    """modes.count = 1000 costs seconds per analysis: it runs on the analysis worker, while
    the parameter services answer and the diagnostics keep their period."""
    launch_node(params={"modes.count": 1000, "modes.model": "variable_tension"})
    monitor_io.send_current(2.0, 0.0, 1 * S)
    started = time.monotonic()
    # while the analysis runs: services answer at once, the 1 s diagnostics keep coming
    ticks_before = len(monitor_io.inbox["diagnostics"])
    answered = []
    while monitor_io.count() == 0 and time.monotonic() - started < 5.0:
        asked = time.monotonic()
        value = ros.get_parameters(["modes.count"])["modes.count"]
        answered.append(time.monotonic() - asked)
        assert value.integer_value == 1000
        ros.spin_for(0.3)
    outputs = monitor_io.wait_outputs(1 * S, timeout=120)
    took = time.monotonic() - started
    assert len(outputs["in_plane"].data) == 1000
    assert answered and max(answered) < 1.0, answered     # asked while it was computing
    if took > 2.5:   # the analysis outlasted the diagnostics period: they kept coming
        assert len(monitor_io.inbox["diagnostics"]) - ticks_before >= 2
    print(f"modes.count 1000 at 2 m/s: analysed in {took:.1f} s, parameter service "
          f"answered in <= {1e3 * max(answered or [0]):.0f} ms meanwhile")


def _cli_analyze(params_file) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cable_buoy_ros.tools.cli", "analyze",
                           "--params", str(params_file), "--model", "taut", "--json"],
                          capture_output=True, text=True, timeout=120, cwd=str(REPO))


def test_a_params_file_typo_is_fatal_in_the_node_and_an_error_in_the_cli(tmp_path,
                                                                        launch_node):
    bad = tmp_path / "typo.yaml"
    bad.write_text(PARAMS_FILE.read_text() + "\n/**:\n  ros__parameters:\n    buoy.mas: 80.0\n")
    node = launch_node("--params-file", str(bad), wait=False)
    assert node.wait(30) == 1
    fatal = [line for line in node.output().splitlines() if "FATAL" in line]
    assert len(fatal) == 1 and "buoy.mas (did you mean buoy.mass?)" in fatal[0]
    cli = _cli_analyze(bad)
    assert cli.returncode == 2 and "buoy.mas (did you mean buoy.mass?)" in cli.stderr
    assert len(cli.stderr.strip().splitlines()) == 1 and "Traceback" not in cli.stderr


def test_an_integral_float_mode_count_is_accepted_by_the_node_and_the_cli(tmp_path, ros,
                                                                         launch_node):
    good = tmp_path / "float_count.yaml"
    good.write_text(PARAMS_FILE.read_text() + "\n/**:\n  ros__parameters:\n    modes.count: 4.0\n")
    launch_node("--params-file", str(good))
    assert ros.get_parameters(["modes.count"])["modes.count"].integer_value == 4
    cli = _cli_analyze(good)
    assert cli.returncode == 0, cli.stderr
    assert len(json.loads(cli.stdout)["in_plane_hz"]) == 4
    half = tmp_path / "half_count.yaml"
    half.write_text(PARAMS_FILE.read_text() + "\n/**:\n  ros__parameters:\n    modes.count: 4.5\n")
    node = launch_node("--params-file", str(half), wait=False)
    assert node.wait(30) == 1 and "modes.count" in node.output()
    assert _cli_analyze(half).returncode == 2
