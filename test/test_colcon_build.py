"""colcon builds the package as ament_python into a temporary workspace.

This is the build an ARM onboard computer runs (README, "Building with colcon"):
console scripts must land in ``<install>/lib/cable_buoy_ros`` (where ``ros2 run``
looks), the package must be registered in the ament index, the params file must
be installed, and nothing may be written into the source tree.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "cable_buoy_ros"
SCRIPTS = ("mooring_monitor", "bag_player", "cable-buoy")
BUILD_LEFTOVERS = ("build", "install", "log")


def _colcon_command() -> list[str]:
    """colcon of this interpreter (the venv's colcon-core), else the one on PATH."""
    try:
        import colcon_core.command  # noqa: F401
    except ImportError:
        found = shutil.which("colcon")
        if found is None:
            pytest.fail("colcon is not installed (pip install -r requirements-dev.txt)")
        return [found]
    return [sys.executable, "-c",
            "import sys; from colcon_core.command import main; sys.exit(main())"]


def _source_tree_artifacts() -> set[str]:
    """Build outputs that setup.py or colcon could leave in the source checkout."""
    found = {name for name in BUILD_LEFTOVERS if (REPO / name).exists()}
    found |= {str(path.relative_to(REPO)) for path in REPO.glob("**/*.egg-info")
              if ".venv" not in path.parts}
    return found


def test_colcon_build_installs_ament_python_package(tmp_path):
    before = _source_tree_artifacts()
    build, install, log = tmp_path / "build", tmp_path / "install", tmp_path / "log"
    env = dict(os.environ)
    env.pop("AMENT_PREFIX_PATH", None)  # must work on a machine without a sourced ROS
    env.pop("COLCON_PREFIX_PATH", None)
    # --base-paths <repo> discovers exactly this package: the crawl stops at the first
    # package it identifies (the repo root), so no --packages-select is needed (and the
    # venv has no colcon-package-selection, which provides that option).
    cmd = _colcon_command() + [
        "--log-base", str(log),
        "build", "--base-paths", str(REPO),
        "--build-base", str(build), "--install-base", str(install), "--merge-install",
    ]
    result = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, (
        f"colcon build failed ({result.returncode}):\n{result.stdout}\n{result.stderr}")
    assert result.stdout.count("Starting >>> ") == 1, result.stdout  # only this package
    assert f"Finished <<< {PACKAGE}" in result.stdout, result.stdout

    marker = install / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE
    assert marker.is_file()
    share = install / "share" / PACKAGE
    assert (share / "package.xml").is_file()
    assert (share / "config" / "table1.yaml").is_file()
    for name in SCRIPTS:
        script = install / "lib" / PACKAGE / name
        assert script.is_file(), f"{script} missing"
        assert os.access(script, os.X_OK), f"{script} is not executable"
        assert not (install / "bin" / name).exists(), "scripts must not go to <install>/bin"

    # The installed module finds the installed share directory, not the source tree.
    site_dirs = sorted(install.glob("lib/python3*/*-packages"))
    assert len(site_dirs) == 1, site_dirs
    probe = subprocess.run(
        [sys.executable, "-c",
         "from cable_buoy_ros.resources import share_path; "
         "print(share_path('config', 'table1.yaml'))"],
        cwd=tmp_path, env={**env, "PYTHONPATH": str(site_dirs[0])}, capture_output=True, text=True,
        timeout=60)
    assert probe.returncode == 0, probe.stderr
    assert Path(probe.stdout.strip()) == share / "config" / "table1.yaml"

    assert _source_tree_artifacts() == before, "colcon build wrote into the source tree"
