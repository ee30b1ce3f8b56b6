"""The node's analysis through the fast path, prepared in the background.

:class:`FastPathAnalyzer` is a drop-in for :func:`cable_buoy_ros.physics.analyze`
(the ``analyze`` of :class:`~cable_buoy_ros.monitor.monitor.Monitor`): it answers
from the :class:`~cable_buoy_ros.physics.SpeedTable` of the parameter set in use
where the table is built and certifies the answer, and computes directly
otherwise.  :meth:`FastPathAnalyzer.prepare_step` builds one more piece of that
table: the piece of a speed the node has been asked for, or a neighbour of
one (``NEIGHBOURS`` either side), so the work follows the currents actually met
and stops when they are covered.  The node calls it on a thread of its own, so
currents keep being answered (directly) while the table is prepared.  A
parameter change replaces the target: the table of the old parameters is
dropped (one table is kept, so memory stays bounded) and preparation starts
again for the new ones.
"""

from __future__ import annotations

import math
import threading

from cable_buoy_ros import physics
from cable_buoy_ros.physics import InfeasibleSystemError

__all__ = ["FastPathAnalyzer", "NEIGHBOURS"]

NEIGHBOURS = 1
"""Base pieces prepared either side of each piece a current fell in."""

WANTED_LIMIT = 16
"""Uncovered speeds remembered for preparation (the newest)."""


class FastPathAnalyzer:
    """``analyze(system, east, north, settings)`` with a table prepared on the side."""

    def __init__(self) -> None:
        self._lock = threading.Condition()
        self._target: tuple | None = None      # (system, settings) of the latest analysis
        self._wanted: list[float] = []         # speeds met, newest last, not yet covered
        self._table: physics.SpeedTable | None = None
        self._infeasible: tuple | None = None  # a target without a table (no equilibrium)
        self.enabled = True                    # False: every answer direct, nothing prepared
        self.fast_answers = 0
        self.direct_answers = 0

    def __call__(self, system, east: float, north: float, settings):
        if not self.enabled:
            self.direct_answers += 1
            return physics.analyze(system, east, north, settings)
        table = self._table
        if table is not None and table.system == system and table.settings == settings:
            result = table.analyze(east, north)
            if result is not None:
                self.fast_answers += 1
                return result
            covered = table.is_built(table.base_index(math.hypot(east, north)) or 0)
        else:
            covered = False
        with self._lock:
            if self._target != (system, settings):
                self._target, self._wanted = (system, settings), []
            speed = math.hypot(east, north)
            if not covered and math.isfinite(speed):
                # the newest speeds first; a storm of currents keeps only the latest few
                self._wanted = self._wanted[-(WANTED_LIMIT - 1):] + [speed]
                self._lock.notify_all()
        self.direct_answers += 1
        return physics.analyze(system, east, north, settings)

    def status_values(self) -> list[tuple[str, str]]:
        """The fast path's state for the diagnostic status."""
        table = self._table
        if table is None or (table.system, table.settings) != self._target:
            pieces = "none"
        else:
            pieces = f"{table.built_count} of {len(table.base_pieces)} built"
        return [("fast path pieces", pieces),
                ("fast path answers", f"{self.fast_answers}/"
                                      f"{self.fast_answers + self.direct_answers}")]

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
        return bool(self._wanted) and self._target != self._infeasible

    def prepare_step(self) -> bool:
        """Build the next piece for the latest parameter set (the newest speed met that no
        piece covers, then its neighbours); False if there was nothing to do.  A table of
        older parameters is dropped first."""
        with self._lock:
            target = self._target
            speed = self._wanted[-1] if self._wanted else None
        if target is None or speed is None:
            return False
        table = self._table
        if table is None or (table.system, table.settings) != target:
            try:
                table = physics.SpeedTable(*target)
            except InfeasibleSystemError:
                self._infeasible = target     # the direct computation reports it
                return False
            self._table = table
        index = table.base_index(speed)
        pending = [] if index is None else [
            i for i in range(max(index - NEIGHBOURS, 0),
                             min(index + NEIGHBOURS, len(table.base_pieces) - 1) + 1)
            if not table.is_built(i)]
        if pending:
            table.build_piece(min(pending, key=lambda i: abs(i - index)))
        if len(pending) <= 1:
            with self._lock:           # this speed is covered, with its neighbours
                if self._target == target and self._wanted and self._wanted[-1] == speed:
                    self._wanted.pop()
        return bool(pending)
