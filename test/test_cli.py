"""The cable-buoy command line, run as a process: outputs, exit codes, one-line errors."""

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import fe_reference as fe
from bag_helpers import REPO, run_cli_batch
from cable_buoy_ros.physics import (AnalysisSettings, SystemParameters, analyze,
                                    solve_equilibrium)
from cable_buoy_ros.physics.equilibrium import compare_closed_form

CLI = [sys.executable, "-m", "cable_buoy_ros.tools.cli"]


def run(*args, check=True):
    result = subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True,
                            timeout=120)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def assert_one_line_error(result, *words):
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    for word in words:
        assert word in lines[0]


def test_analyze_json_matches_hand_calculation_at_the_buoy():
    out = json.loads(run("analyze", "--current", "1.0", "--json", "--modes", "4").stdout)
    system = SystemParameters()
    drag = 0.5 * 1025 * 0.4 * math.pi * 0.3**2          # buoy drag at 1 m/s
    net = system.net_buoyancy
    equilibrium = out["equilibrium"]
    assert equilibrium["tension_buoy"] == pytest.approx(math.hypot(net, drag), rel=1e-12)
    assert equilibrium["angle_buoy_deg"] == pytest.approx(math.degrees(math.atan2(net, drag)))
    assert equilibrium["tension_anchor"] < equilibrium["tension_buoy"]
    assert len(out["in_plane_hz"]) == len(out["out_of_plane_hz"]) == 4
    assert np.all(np.diff(out["in_plane_hz"]) > 0)
    assert out["nondimensional"]["z1"] == pytest.approx(system.mass_ratio)
    assert {item["source"] for item in out["viv"]} == {"cable", "buoy"}
    assert equilibrium["closed_form_valid"] is True


def test_current_vector_sets_the_plane():
    out = json.loads(run("analyze", "--current", "0.3", "-0.4", "--json").stdout)
    east, north, up = out["equilibrium"]["buoy_position"]
    assert east / north == pytest.approx(0.3 / -0.4)
    assert up > 39.0


def test_human_table_and_variable_tension_model():
    text = run("analyze", "--model", "variable_tension", "--modes", "3").stdout
    assert "model variable_tension" in text and "tension buoy" in text
    # the table's numbers, to the digits printed: the core's frequencies, and the buoy's
    # force balance P^L = sqrt((B - W)^2 + H^2)
    rows = [line.split() for line in text.splitlines()
            if re.fullmatch(r"\s+\d+(\s+[\d.]+){2}", line)]
    direct = analyze(SystemParameters(), 1.0, 0.0,
                     AnalysisSettings(model="variable_tension", mode_count=3))
    assert [int(row[0]) for row in rows] == [1, 2, 3]
    assert [float(row[1]) for row in rows] == pytest.approx(direct.in_plane_hz, abs=6e-6)
    assert [float(row[2]) for row in rows] == pytest.approx(direct.out_of_plane_hz, abs=6e-6)
    system = SystemParameters()
    printed = float(re.search(r"tension buoy\s+([\d.]+) N", text).group(1))
    assert printed == pytest.approx(math.hypot(system.net_buoyancy, system.buoy_drag(1.0)),
                                    abs=6e-3)


def test_modes_limits_of_the_paper():
    free = json.loads(run("modes", "--lambda-over-pi", "3", "--z1", "0", "--modes", "5",
                          "--json").stdout)
    assert free["in_plane"] == pytest.approx([0.5, 1.5, 2.5, 3.5, 4.5], abs=1e-12)   # eq (34)
    assert free["out_of_plane"] == pytest.approx([0.5, 1.5, 2.5, 3.5, 4.5], abs=1e-12)
    fixed = json.loads(run("modes", "--lambda-over-pi", "6", "--z1", "inf", "--modes", "6",
                           "--json").stdout)
    roots = np.array(fixed["in_plane"]) * math.pi
    symmetric = roots[np.abs(np.sin(roots / 2)) > 1e-6]
    lam2 = (6 * math.pi)**2                      # eq (35): eta - eta^3/lambda^2 = 2 tan(eta/2)
    assert symmetric - symmetric**3 / lam2 == pytest.approx(2 * np.tan(symmetric / 2), abs=1e-8)
    assert fixed["out_of_plane"] == pytest.approx([1, 2, 3, 4, 5, 6])


@pytest.mark.parametrize("figure", ["3", "4", "5", "9", "moordyn"])
def test_sweep_writes_each_figure(tmp_path, figure):
    path = tmp_path / f"figure{figure}.png"
    run("sweep", "--figure", figure, "--out", path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20000
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_the_figures_plot_what_the_independent_references_give():
    """The curves of Figures 3-5 (as ``sweep`` draws them) against the test's own FE
    spectra and DOP853 equilibrium, at points across each panel."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot

    from cable_buoy_ros.tools import figures
    try:
        lines = figures.figure5(pyplot).axes[0].get_lines()[:6]        # one curve per mode
        for i in (0, 100, 200, 300, 400):                             # z_1 from 0.01 to 1000
            plotted = np.array([line.get_ydata()[i] for line in lines])
            reference = fe.out_of_plane_eta(lines[0].get_xdata()[i], 6) / math.pi
            assert np.max(np.abs(plotted / reference - 1)) < 1e-9
        strain = figures.table1_strain()
        for axis, mass_ratio in zip(figures.figure4(pyplot).axes, figures.FIGURE4_MASS_RATIOS):
            lines = axis.get_lines()[:8]
            for i in (40, 200, 360):                                  # lambda/pi 1, 5, 9
                lambda_over_pi = lines[0].get_xdata()[i]
                plotted = np.array([line.get_ydata()[i] for line in lines])
                reference = fe.in_plane_eta((lambda_over_pi * math.pi)**2, mass_ratio,
                                            strain, 8) / math.pi
                assert np.max(np.abs(plotted / reference - 1)) < 1e-9
        tension_axes, angle_axes = figures.figure3(pyplot).axes
        system = SystemParameters()
        for speed, closed_tension, numerical_tension, closed_angle, numerical_angle in zip(
                figures.FIGURE3_SPEEDS, tension_axes.get_lines()[0::2],
                tension_axes.get_lines()[1::2], angle_axes.get_lines()[0::2],
                angle_axes.get_lines()[1::2]):
            reference = fe.EquilibriumReference(system, speed)
            arc = numerical_tension.get_xdata()
            np.testing.assert_allclose(numerical_tension.get_ydata(), reference.tension(arc),
                                       rtol=1e-7)
            np.testing.assert_allclose(numerical_angle.get_ydata(),
                                       np.degrees(reference.angle(arc)), rtol=1e-6)
            # the closed form (eqs 17-20) off by what the package reports (0.002 % at
            # 0.5 m/s ... 8.8 % in angle at 2 m/s, where it is not valid), within the
            # paper's stated 0.4 % and 2 % where it is valid
            arc = closed_tension.get_xdata()
            tension_off = np.max(np.abs(closed_tension.get_ydata() / reference.tension(arc) - 1))
            angle_off = np.max(np.abs(np.radians(closed_angle.get_ydata())
                                      / reference.angle(arc) - 1))
            reported = compare_closed_form(system, solve_equilibrium(system, speed))
            assert tension_off == pytest.approx(reported.tension_deviation, rel=1e-2)
            assert angle_off == pytest.approx(reported.angle_deviation, rel=1e-2)
            assert reported.valid == (tension_off < 4e-3 and angle_off < 2e-2)
    finally:
        pyplot.close("all")


def test_figure9_and_the_moordyn_figure_plot_what_the_references_give():
    """Figure 9's curves against the FE spectrum at lambda^2 and strain from the DOP853
    equilibrium; the MoorDyn figure's dots are the kept MoorDyn frequencies, the full
    model's curves pass within 0.1 % of every one of them, and the taut model's miss each
    by 2 % or more (up to 25 % at 2 m/s: what the figure is there to show)."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot

    from cable_buoy_ros.tools import figures
    system = SystemParameters()
    try:
        axes = figures.figure9(pyplot).axes
        speeds = axes[0].get_lines()[0].get_xdata()
        for i in (0, 50, 100, 150, 200):                              # 0, 1, 2, 3, 4 m/s
            _, c, _, strain = fe.EquilibriumReference(system, speeds[i]).coefficients()
            for axis, mass_ratio in zip(axes, figures.FIGURE9_MASS_RATIOS):
                plotted = np.array([line.get_ydata()[i] for line in axis.get_lines()[:6]])
                reference = fe.in_plane_eta(float(c(1.0))**2, mass_ratio, strain, 6) / math.pi
                assert np.max(np.abs(plotted / reference - 1)) < 1e-7, (speeds[i], mass_ratio)
        cases = json.loads(figures.MOORDYN_REFERENCE.read_text())["cases"]
        axes = figures.figure_moordyn(pyplot).axes
        masses = sorted({case["buoy_mass"] for case in cases})
        taut_misses = []
        for index, axis in enumerate(axes):
            mass, family = masses[index // 2], ("in_plane_hz", "out_of_plane_hz")[index % 2]
            lines = axis.get_lines()                 # 3 modes per model, then the dots
            taut, full, dots = lines[0:3], lines[6:9], lines[9]
            expected = [(case["current_speed"], hz) for case in cases
                        if case["buoy_mass"] == mass for hz in case[family][:3]]
            assert list(zip(dots.get_xdata(), dots.get_ydata())) == expected
            for k, (speed, hz) in enumerate(expected):
                at = int(np.argmin(np.abs(full[0].get_xdata() - speed)))
                assert full[0].get_xdata()[at] == pytest.approx(speed, abs=1e-12)
                assert abs(full[k % 3].get_ydata()[at] / hz - 1) < 1e-3, (mass, family, speed)
                taut_misses.append(abs(taut[k % 3].get_ydata()[at] / hz - 1))
        assert min(taut_misses) > 0.02 and 0.24 < max(taut_misses) < 0.26
    finally:
        pyplot.close("all")


def test_errors_are_one_line_exit_2(tmp_path):
    typo = tmp_path / "typo.yaml"
    typo.write_text("mooring_monitor:\n  ros__parameters:\n    buoy:\n      mas: 80.0\n")
    heavy = tmp_path / "heavy.yaml"
    heavy.write_text("/**:\n  ros__parameters:\n    buoy.mass: 500.0\n")
    tiny = tmp_path / "tiny.yaml"        # in range before: overflow in the eigenproblem
    tiny.write_text("/**:\n  ros__parameters:\n    cable.length: 1.0e-300\n")
    cases = [
        (("analyze", "--current", "11"), ("out of range",)),
        (("analyze", "--current", "1", "2", "3"), ("--current",)),
        (("analyze", "--current", "nan"), ("not a number",)),
        (("analyze", "--params", tmp_path / "missing.yaml"), ("not found",)),
        (("modes", "--lambda-over-pi", "-1", "--z1", "1"), ("--lambda-over-pi",)),
        # lambda^2 overflowed (a traceback); a finite z1 past the bound lost the roots
        (("modes", "--lambda-over-pi", "1e300", "--z1", "1"), ("--lambda-over-pi", "1e+06")),
        (("modes", "--lambda-over-pi", "1", "--z1", "1e300"), ("--z1", "or inf")),
        (("analyze", "--params", tiny), ("cable.length",)),
        (("frobnicate",), ("invalid choice",)),
        (("analyze", "--params", typo), ("buoy.mas",)),
        (("analyze", "--params", heavy), ("cannot stay taut",)),
        # a suffix matplotlib cannot write, or none: a ValueError traceback, after drawing
        (("sweep", "--figure", "3", "--out", tmp_path / "f.xyz"), ("cannot write an image",)),
        (("sweep", "--figure", "3", "--out", tmp_path / "fig"), ("(no suffix)",)),
        # below 1e-155, eq (30)'s axial terms overflowed into a spurious root (exit 0)
        (("modes", "--lambda-over-pi", "1", "--z1", "1", "--eps", "1e-160"), (">= 1e-100",)),
    ]
    results = run_cli_batch(*(args for args, _ in cases))
    for (args, words), result in zip(cases, results):
        assert_one_line_error(result, *words)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["heavy.yaml", "tiny.yaml",
                                                          "typo.yaml"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_command_imports_is_exit_130(sig):
    """SIGINT or SIGTERM 0.2 s after ``cable-buoy`` starts (its console script), while
    numpy and scipy import: exit 130 and no traceback, as its commands end on them."""
    script = Path(sys.executable).parent / "cable-buoy"
    process = subprocess.Popen([str(script), "analyze", "--current", "1"], text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    time.sleep(0.2)                # deliberately early: the point is the import
    process.send_signal(sig)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in stderr, stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_a_library_swallows_while_importing_still_ends_the_program(tmp_path, sig):
    """A signal whose KeyboardInterrupt a bare ``except:`` swallows during the imports (fresh75:
    the node came up and ran on after SIGINT 0.3 s into ``ros2 run``) still ends the console
    script with the program's interrupted status, and its main() never runs."""
    (tmp_path / "swallowing.py").write_text(
        "import os, signal, time\n"
        "try:\n"
        f"    os.kill(os.getpid(), {int(sig)})\n"
        "    time.sleep(5)\n"
        "except:  # noqa: E722 -- as a library's import-time code may\n"
        "    pass\n"
        "def main():\n"
        "    return 99\n")
    result = subprocess.run(
        [sys.executable, "-c", "import sys; from cable_buoy_ros.tools import entry_points; "
                               "sys.exit(entry_points._run('swallowing', 7))"],
        env={**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(REPO)])},
        capture_output=True, text=True, timeout=60)
    assert (result.returncode, result.stderr) == (7, "")


def test_a_reader_gone_ends_the_command_quietly():
    """``cable-buoy analyze | head -3``: the pipe closed before the output is written ends the
    command with the status of a writer killed by SIGPIPE (141, as cat's), no message (it
    printed "error: [Errno 32] Broken pipe", exit 2)."""
    process = subprocess.Popen(CLI + ["analyze", "--current", "1"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    process.stdout.close()
    stderr = process.stderr.read()
    assert process.wait(timeout=120) == 141, stderr
    assert stderr == ""


def test_json_is_strict_for_infinite_values(tmp_path):
    """A neutrally buoyant cable's weight ratio and ``--z1 inf`` are infinite: null in the
    JSON (it printed Infinity, which JSON.parse refuses)."""
    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")
    neutral = tmp_path / "neutral.yaml"
    neutral.write_text("/**:\n  ros__parameters:\n    cable.density: 1025.0\n")
    summary = json.loads(run("analyze", "--params", neutral, "--json").stdout,
                         parse_constant=refuse)
    assert summary["equilibrium"]["weight_ratio"] is None
    assert all(value is not None for value in summary["in_plane_hz"])
    modes = json.loads(run("modes", "--lambda-over-pi", "1", "--z1", "inf", "--json").stdout,
                       parse_constant=refuse)
    assert modes["z1"] is None and len(modes["in_plane"]) == len(modes["out_of_plane"])


def test_analyze_json_is_strict_where_the_closed_form_has_no_value(tmp_path):
    """A cable buoyant enough in a fast current: eq (20)'s squared tension is negative, so
    the closed form has no tension there -- null in the JSON (strict: no NaN), not valid, and
    no warning on stderr; "none" in the table (a TypeError traceback before)."""
    params = tmp_path / "buoyant.yaml"
    params.write_text("/**:\n  ros__parameters:\n    cable.density: 900.0\n"
                      "    cable.diameter: 0.15\n")
    result = run("analyze", "--params", params, "--current", "3", "--json")
    assert result.stderr == ""

    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")
    summary = json.loads(result.stdout, parse_constant=refuse)
    equilibrium = summary["equilibrium"]
    assert equilibrium["closed_form_tension_deviation"] is None
    assert equilibrium["closed_form_valid"] is False
    assert 0 < equilibrium["angle_anchor_deg"] < 90
    table = run("analyze", "--params", params, "--current", "3")
    assert table.stderr == ""
    assert re.search(r"closed form NOT valid \(angle [0-9.e+-]+ %, tension none\)", table.stdout)


def test_analyze_json_has_damping_ratios_aligned_with_the_frequencies():
    full = json.loads(run("analyze", "--current", "1.0", "--json").stdout)
    assert full["model"] == "full"                        # the default
    for family in ("in_plane", "out_of_plane"):
        ratios = full[f"{family}_damping_ratio"]
        assert len(ratios) == len(full[f"{family}_hz"]) == 6
        assert all(r is not None and r > 0 for r in ratios)
    east, north, up = full["equilibrium"]["buoy_position"]
    inextensible = full["equilibrium"]["buoy_position_inextensible"]
    # the elastic cable is longer by its mean strain P/EA: between the anchor's and the
    # buoy's (3.3e-4 of 40 m between 3.0e-4 and 3.7e-4)
    stretch = math.hypot(east, up) / math.hypot(inextensible[0], inextensible[2]) - 1
    axial_stiffness = SystemParameters().cable.axial_stiffness
    assert full["equilibrium"]["tension_anchor"] / axial_stiffness < stretch \
        < full["equilibrium"]["tension_buoy"] / axial_stiffness
    # the numbers are the core's own (the command adds no physics of its own)
    direct = analyze(SystemParameters(), 1.0, 0.0)
    assert full["in_plane_damping_ratio"] == direct.in_plane_damping_ratio.tolist()
    assert full["out_of_plane_hz"] == direct.out_of_plane_hz.tolist()
    taut = json.loads(run("analyze", "--current", "1.0", "--model", "taut", "--json").stdout)
    assert taut["in_plane_damping_ratio"] == [None] * 6    # no drag in the model
