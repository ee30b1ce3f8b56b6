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


def _run(module: str, interrupted: int) -> int:
    # SIGINT and SIGTERM (unless the parent had them ignored) raise KeyboardInterrupt during
    # the imports, and are noted: a library's bare ``except:`` at import time can swallow
    # the KeyboardInterrupt, and the node then started and ran on (fresh75)
    received: list[int] = []

    def interrupt(signum, frame):
        received.append(signum)
        raise KeyboardInterrupt

    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
    replaced = {number: handler for number, handler in handlers.items()
                if handler in (signal.default_int_handler, signal.SIG_DFL)}
    for number in replaced:
        signal.signal(number, interrupt)
    try:
        main = importlib.import_module(module).main
    except KeyboardInterrupt:
        return interrupted
    finally:
        for number, handler in replaced.items():
            signal.signal(number, handler)
    if received:
        return interrupted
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
