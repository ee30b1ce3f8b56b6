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
again for the new ones.  With :attr:`FastPathAnalyzer.table_store` (the node's
``table_store`` option) the table of a parameter set starts from the pieces kept there,
and every piece built is kept (:class:`~cable_buoy_ros.monitor.table_store.TableStore`),
so a restarted node answers from its table as soon as it has loaded it.
"""

from __future__ import annotations

import math
import threading

from cable_buoy_ros import physics
from cable_buoy_ros.monitor.table_store import TableStore, store_for
from cable_buoy_ros.physics import InfeasibleSystemError

__all__ = ["FastPathAnalyzer", "PreparationCancelled", "NEIGHBOURS"]

NEIGHBOURS = 1
"""Base pieces prepared either side of each piece a current fell in."""

WANTED_LIMIT = 16
"""Uncovered speeds remembered for preparation (the newest)."""


class PreparationCancelled(Exception):
    """The table's preparation was cancelled (:meth:`FastPathAnalyzer.cancel`)."""


class FastPathAnalyzer:
    """``analyze(system, east, north, settings)`` with a table prepared on the side."""

    def __init__(self) -> None:
        self._lock = threading.Condition()
        self._target: tuple | None = None      # (system, settings) of the latest analysis
        self._wanted: list[float] = []         # speeds met, newest last, not yet covered
        self._table: physics.SpeedTable | None = None
        # (target, reason) of a parameter set whose table could not be built: not retried
        self._unprepared: tuple | None = None
        self.enabled = True                    # False: every answer direct, nothing prepared
        self.table_store = ""                  # directory of the kept tables ("" = none)
        self._store: tuple = ("", None, None)  # (directory, TableStore, why there is none)
        self.fast_answers = 0
        self.direct_answers = 0
        self._cancelled = threading.Event()    # set by cancel(): stop building, for good

    def __call__(self, system, east: float, north: float, settings):
        result = self.from_table(system, east, north, settings)
        if result is not None:
            return result
        if not self.enabled:
            self.direct_answers += 1
            return physics.analyze(system, east, north, settings)
        table = self._table
        speed = math.hypot(east, north)
        covered = False
        if table is not None and table.system == system and table.settings == settings:
            index = table.base_index(speed)
            covered = index is None or table.is_built(index)   # above the table: nothing to do
        # the answer first: preparation starts after it, so it never competes with the
        # answer it is there to speed up (on a cold node the first one takes longest)
        try:
            return physics.analyze(system, east, north, settings)
        finally:
            self.direct_answers += 1
            with self._lock:
                if self._target != (system, settings):
                    self._target, self._wanted = (system, settings), []
                if not covered and math.isfinite(speed):
                    # the newest speeds first; a storm of currents keeps only the latest few
                    self._wanted = self._wanted[-(WANTED_LIMIT - 1):] + [speed]
                    self._lock.notify_all()

    def from_table(self, system, east: float, north: float, settings):
        """The table's answer, or None where it has none (not prepared, declined, other
        parameters, disabled): tens of microseconds, so the node gives it at once, in the
        callback that received the current, and leaves the rest to its worker."""
        table = self._table
        if not self.enabled or table is None or table.system != system \
                or table.settings != settings:
            return None
        try:
            result = table.analyze(east, north)
        except Exception:  # noqa: BLE001 -- the direct computation then answers, or says why
            return None
        if result is not None:
            self.fast_answers += 1
        return result

    def status_values(self) -> list[tuple[str, str]]:
        """The fast path's state for the diagnostic status."""
        table = self._table
        if self._unprepared is not None and self._unprepared[0] == self._target:
            pieces = f"not prepared: {self._unprepared[1]}"
        elif table is None or (table.system, table.settings) != self._target:
            pieces = "none"
        else:
            pieces = f"{table.built_count} of {len(table.base_pieces)} built"
            if self._has_work():
                pieces += ", preparing"
        directory, store, problem = self._store
        if not directory:
            kept = "no"
        elif problem is not None:
            kept = f"no: {problem}"
        else:
            kept = directory + (f" ({store.problems[-1]})" if store and store.problems else "")
        return [("fast path pieces", pieces),
                ("fast path answers", f"{self.fast_answers}/"
                                      f"{self.fast_answers + self.direct_answers}"),
                ("fast path tables kept in", kept)]

    def _kept_tables(self) -> TableStore | None:
        """The store of :attr:`table_store` (made when the directory changes; None if empty
        or it cannot be made, and the status says why)."""
        directory = self.table_store
        if directory != self._store[0]:
            store = problem = None
            try:
                store = store_for(directory)
            except OSError as exc:
                problem = f"cannot create the directory ({exc.strerror or exc})"
            self._store = (directory, store, problem)
        return self._store[1]

    @property
    def table(self) -> physics.SpeedTable | None:
        """The table being prepared or in use (None before the first)."""
        return self._table

    def wait_for_work(self, timeout: float | None = None) -> bool:
        """Block until there is a piece to build (True) or ``timeout`` passes (False)."""
        with self._lock:
            return self._lock.wait_for(self._has_work, timeout)

    def wake(self) -> None:
        with self._lock:
            self._lock.notify_all()

    def cancel(self) -> None:
        """Stop preparing, for good: a piece being built stops before its next direct
        computation (the node's shutdown; what was built before stays)."""
        self._cancelled.set()
        self.wake()

    def _until_cancelled(self, function, items):
        """``map`` for the table's build that stops between its direct computations once
        :meth:`cancel` is called (raising :class:`PreparationCancelled`)."""
        for item in items:
            if self._cancelled.is_set():
                raise PreparationCancelled
            yield function(item)

    def _has_work(self) -> bool:
        return bool(self._wanted) and (self._unprepared is None
                                       or self._unprepared[0] != self._target)

    def prepare_step(self) -> bool:
        """Build the next piece for the latest parameter set (the newest speed met that no
        piece covers, then its neighbours); False if there was nothing to do.  A table of
        older parameters is dropped first.  A parameter set whose table fails to build (no
        equilibrium, which the direct computation reports; or any numerical failure) is
        not tried again, and its status says why: its currents stay direct."""
        with self._lock:
            target = self._target
            speed = self._wanted[-1] if self._wanted else None
        if target is None or speed is None or not self._has_work() or self._cancelled.is_set():
            return False
        table = self._table
        store = self._kept_tables()
        try:
            if table is None or (table.system, table.settings) != target:
                stored = store.load(*target) if store is not None else None
                # cancellable from the new table's mode-count scan on; a stored one's builds
                table = self._table = stored or physics.SpeedTable(
                    *target, workers=self._until_cancelled)
                table.workers = self._until_cancelled
            index = table.base_index(speed)
            pending = [] if index is None else [
                i for i in range(max(index - NEIGHBOURS, 0),
                                 min(index + NEIGHBOURS, len(table.base_pieces) - 1) + 1)
                if not table.is_built(i)]
            if pending:
                table.build_piece(min(pending, key=lambda i: abs(i - index)))
                if store is not None:
                    store.save(table)
        except PreparationCancelled:
            return False
        except InfeasibleSystemError:
            self._unprepared = target, "no taut equilibrium"
            return False
        except Exception as exc:  # noqa: BLE001 -- the node must keep answering, directly
            self._unprepared = target, f"{type(exc).__name__}: {exc}"
            return False
        if len(pending) <= 1:
            with self._lock:           # this speed is covered, with its neighbours
                if self._target == target and self._wanted and self._wanted[-1] == speed:
                    self._wanted.pop()
        return bool(pending)
