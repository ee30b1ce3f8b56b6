"""The layer rule: the physics core, the monitor's decisions and the CDR encoder run without
rclpy (so the offline tools and the core stay usable, and testable, without ROS)."""

import os
import subprocess
import sys

import pytest

from conftest import REPO


@pytest.mark.parametrize("module", ["cable_buoy_ros.physics", "cable_buoy_ros.monitor",
                                    "cable_buoy_ros.cdr"])
def test_does_not_import_rclpy(module):
    code = (f"import sys, {module}; "
            "sys.exit(1 if any(m == 'rclpy' or m.startswith('rclpy.') for m in sys.modules) "
            "else 0)")
    result = subprocess.run([sys.executable, "-c", code], cwd=str(REPO),
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    assert result.returncode == 0
