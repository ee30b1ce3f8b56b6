"""Speed tables kept on disk, so a parameter set's fast path is built once, not per run.

A :class:`~cable_buoy_ros.physics.SpeedTable` costs thousands of direct updates for the
``full`` model (about 40 s for 0-2.2 m/s on one core), and a node restart, every bag of a
fleet's archive and every replay of one record would otherwise build it again.
:class:`TableStore` keeps each parameter set's built pieces in one ``.npz`` file of a
directory (:meth:`SpeedTable.to_arrays`, no pickles), named by a digest of

* the parameter set (every model input and analysis setting, floats bit-exact), and
* the code that certified it: the physics package's source files, the numpy and scipy
  versions and the machine's architecture,

so a table is only ever used for the parameter set and code it was certified with; any
change of either simply finds no file.  The file keeps the counts of currents met on the
pieces not built too (:attr:`SpeedTable.currents_met`), so :class:`TableOnDemand`'s rule
adds up across the runs: a piece met by few currents in each of many bags is built once
enough have met it in all.  Pieces depend on the parameter set alone, so a
loaded table answers as the one that was built.  :meth:`TableStore.save` merges what the
file has (another process may have added pieces meanwhile), under a lock on a ``.lock``
file beside it, and replaces it atomically: readers see the old file or the new one,
never part of one.  Processes that start on one parameter set at the same time may each
build the same piece before either has stored it; the store spares the ones after.  A
file that cannot be read is reported (:attr:`TableStore.problems`) and treated as
absent; the next save replaces it.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import platform
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
import scipy

from cable_buoy_ros import physics
from cable_buoy_ros.physics import AnalysisSettings, SpeedTable, SystemParameters, to_mapping

__all__ = ["TableStore", "store_for", "table_key"]

_SUFFIX = ".npz"

# the process's umask, read once: setting it to read it is not safe with threads running
_UMASK = os.umask(0)
os.umask(_UMASK)


@lru_cache(maxsize=1)
def _code_digest() -> str:
    """Digest of what certifies a table: the physics sources and the numerical libraries."""
    digest = hashlib.sha256()
    for path in sorted(Path(physics.__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(f"numpy {np.__version__} scipy {scipy.__version__} "
                  f"{platform.machine()}".encode())
    return digest.hexdigest()


def table_key(system: SystemParameters, settings: AnalysisSettings) -> str:
    """The file stem of a parameter set's table: a digest of its every input (floats as
    their exact hexadecimal text) and of the code that certifies the table."""
    items = sorted(to_mapping(system, settings).items())
    text = "\n".join(f"{name}={value.hex() if isinstance(value, float) else value!r}"
                     for name, value in items)
    return hashlib.sha256(f"{_code_digest()}\n{text}".encode()).hexdigest()[:32]


def store_for(directory: str) -> "TableStore | None":
    """The store of a ``table_store`` option's value (``~`` expanded), None if it is empty.

    Raises
    ------
    OSError
        If the directory cannot be created, or ``~user`` names no user.
    """
    if not directory:
        return None
    try:
        path = Path(directory).expanduser()
    except RuntimeError as exc:      # "Could not determine home directory"
        raise OSError(f"{directory}: {exc}") from None
    return TableStore(path)


class TableStore:
    """A directory of speed tables, one file per parameter set (see the module docstring).

    Parameters
    ----------
    directory : path-like
        Created (with its parents) if it does not exist.

    Raises
    ------
    OSError
        If the directory cannot be created.
    """

    def __init__(self, directory: str | os.PathLike) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.problems: list[str] = []
        """One line per file that could not be read or written (treated as absent)."""

    def path(self, system: SystemParameters, settings: AnalysisSettings) -> Path:
        """The file of this parameter set's table."""
        return self.directory / (table_key(system, settings) + _SUFFIX)

    def load(self, system: SystemParameters, settings: AnalysisSettings
             ) -> SpeedTable | None:
        """The stored table of this parameter set, or None if there is none (or it cannot
        be read: :attr:`problems` says why)."""
        path = self.path(system, settings)
        try:
            # opened here: np.load leaves its own handle open when the archive is damaged
            with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as arrays:
                return SpeedTable.from_arrays(system, settings, arrays)
        except FileNotFoundError:
            return None
        except Exception as exc:  # noqa: BLE001 -- whatever is wrong with it, it is rebuilt
            self.problems.append(f"{path}: unreadable speed table "
                                 f"({type(exc).__name__}: {exc}), rebuilt")
            return None

    def save(self, table: SpeedTable) -> Path | None:
        """Store ``table``, with the pieces the stored one has that it lacks taken into it
        (:meth:`SpeedTable.merge`), atomically; writers of one file (processes of a cluster,
        a node) take turns, so none loses another's pieces.  Returns the file, or None if it
        could not be written (:attr:`problems` says why)."""
        path = self.path(table.system, table.settings)
        try:
            with open(path.with_suffix(".lock"), "a") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)        # released when the file is closed
                return self._save_locked(table, path)
        except OSError as exc:
            self.problems.append(f"{path}: speed table not stored ({exc})")
            return None

    def _save_locked(self, table: SpeedTable, path: Path) -> Path:
        stored = self.load(table.system, table.settings)
        if stored is not None:
            try:
                table.merge(stored)
            except ValueError as exc:       # another domain (another machine's bisection)
                self.problems.append(f"{path}: {exc}; replaced")
            else:
                if table.built_count == stored.built_count and \
                        table.currents_met == stored.currents_met:
                    return path                                 # nothing new to keep
        with tempfile.NamedTemporaryFile(dir=self.directory, prefix=f".{path.stem}.",
                                         suffix=".partial", delete=False) as handle:
            partial = Path(handle.name)
        try:
            with open(partial, "wb") as handle:
                np.savez(handle, **table.to_arrays())
                handle.flush()
                os.fsync(handle.fileno())
                # readable as a plain open() would make it (the workers of a cluster)
                os.fchmod(handle.fileno(), 0o666 & ~_UMASK)
            os.replace(partial, path)
        except BaseException:
            partial.unlink(missing_ok=True)
            raise
        return path
