"""The node's analysis through the fast path, prepared in the background.

:class:`FastPathAnalyzer` is a drop-in for :func:`cable_buoy_ros.physics.analyze`
(the ``analyze`` of :class:`~cable_buoy_ros.monitor.monitor.Monitor`): it answers
from the :class:`~cable_buoy_ros.physics.SpeedTable` of the parameter set in use
where the table is built and certifies the answer, and computes directly
otherwise.  :meth:`FastPathAnalyzer.prepare_step` builds one more piece of that
table, nearest the latest current first; the node calls it on a thread of its
own, so currents keep being answered (directly) while the table is prepared.  A
parameter change replaces the target: the table of the old parameters is
dropped (one table is kept, so memory stays bounded) and preparation starts
again for the new ones.
"""

from __future__ import annotations

import math
import threading

from cable_buoy_ros import physics
from cable_buoy_ros.physics import InfeasibleSystemError

__all__ = ["FastPathAnalyzer"]


class FastPathAnalyzer:
    """``analyze(system, east, north, settings)`` with a table prepared on the side."""

    def __init__(self) -> None:
        self._lock = threading.Condition()
        self._target: tuple | None = None      # (system, settings) of the latest analysis
        self._speed = 0.0
        self._table: physics.SpeedTable | None = None
        self._infeasible: tuple | None = None  # a target without a table (no equilibrium)
        self.fast_answers = 0
        self.direct_answers = 0

    def __call__(self, system, east: float, north: float, settings):
        table = self._table
        with self._lock:
            if self._target != (system, settings):
                self._target = (system, settings)
                self._lock.notify_all()
            speed = math.hypot(east, north)
            if math.isfinite(speed):
                self._speed = speed
        if table is not None and table.system == system and table.settings == settings:
            result = table.analyze(east, north)
            if result is not None:
                self.fast_answers += 1
                return result
        self.direct_answers += 1
        return physics.analyze(system, east, north, settings)

    @property
    def table(self) -> physics.SpeedTable | None:
        """The table of the parameter set in use (None before the first piece is built)."""
        return self._table

    def wait_for_work(self, timeout: float | None = None) -> bool:
        """Block until there is a piece to build (True) or ``timeout`` passes (False)."""
        with self._lock:
            return self._lock.wait_for(self._has_work, timeout)

    def wake(self) -> None:
        with self._lock:
            self._lock.notify_all()

    def _has_work(self) -> bool:
        table = self._table
        if self._target is None or self._target == self._infeasible:
            return False
        if table is None or (table.system, table.settings) != self._target:
            return True
        return not table.complete

    def prepare_step(self) -> bool:
        """Build the next piece for the latest parameter set; False if there was nothing to
        do.  A table of older parameters is dropped first."""
        with self._lock:
            target, speed = self._target, self._speed
        if target is None:
            return False
        table = self._table
        if table is None or (table.system, table.settings) != target:
            try:
                table = physics.SpeedTable(*target)
            except InfeasibleSystemError:
                self._infeasible = target     # the direct computation reports it
                return False
            self._table = table
        order = table.build_order(speed)
        if not order:
            return False
        table.build_piece(order[0])
        return True
