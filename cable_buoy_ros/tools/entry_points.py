"""The console scripts (``ros2 run cable_buoy_ros ...``, ``cable-buoy``).

Each imports its program only once it runs: Ctrl-C while numpy, scipy and rclpy are
importing (up to 2 s here, longer on a small onboard computer) then ends it as Ctrl-C
ends it later -- quietly, with the program's exit status -- instead of a
KeyboardInterrupt traceback from inside an import, before the program could install
its handling (the console script imports its function first).
"""

from __future__ import annotations

import importlib

__all__ = ["mooring_monitor", "bag_player", "cable_buoy"]


def _run(module: str, interrupted: int) -> int:
    try:
        main = importlib.import_module(module).main
    except KeyboardInterrupt:
        return interrupted
    return main()


def mooring_monitor() -> int:
    """The node; 0 after SIGINT, as once it runs."""
    return _run("cable_buoy_ros.ros.mooring_monitor", 0)


def bag_player() -> int:
    """The live bag player; 130 after SIGINT, as once it runs."""
    return _run("cable_buoy_ros.bags.bag_player", 130)


def cable_buoy() -> int:
    """The ``cable-buoy`` command line; 130 after SIGINT, as once it runs."""
    return _run("cable_buoy_ros.tools.cli", 130)
