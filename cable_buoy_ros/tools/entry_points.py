"""The console scripts (``ros2 run cable_buoy_ros ...``, ``cable-buoy``).

Each imports its program only once it runs: SIGINT or SIGTERM while numpy, scipy and
rclpy are importing (up to 2 s here, longer on a small onboard computer) then ends it
as either ends it later -- quietly, with the program's exit status -- instead of a
KeyboardInterrupt traceback from inside an import (SIGINT) or death by the signal
(SIGTERM), before the program could install its handling (a console script imports
its function first).  Once imported, the program handles both itself.
"""

from __future__ import annotations

import importlib
import signal

__all__ = ["mooring_monitor", "bag_player", "cable_buoy"]


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _run(module: str, interrupted: int) -> int:
    # SIGTERM as Ctrl-C during the imports, unless the parent had it ignored
    terminate = signal.getsignal(signal.SIGTERM)
    if terminate is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _interrupt)
    try:
        main = importlib.import_module(module).main
    except KeyboardInterrupt:
        return interrupted
    finally:
        if terminate is signal.SIG_DFL:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
    return main()


def mooring_monitor() -> int:
    """The node; 0 after SIGINT or SIGTERM, as once it runs."""
    return _run("cable_buoy_ros.ros.mooring_monitor", 0)


def bag_player() -> int:
    """The live bag player; 130 after SIGINT or SIGTERM, as once it runs."""
    return _run("cable_buoy_ros.bags.bag_player", 130)


def cable_buoy() -> int:
    """The ``cable-buoy`` command line; 130 after SIGINT or SIGTERM, as its commands."""
    return _run("cable_buoy_ros.tools.cli", 130)
