"""Speed tables kept on disk, so a parameter set's fast path is built once, not per run.

A :class:`~cable_buoy_ros.physics.SpeedTable` costs thousands of direct updates for the
``full`` model (about 40 s for 0-2.2 m/s on one core), and a node restart, every bag of a
fleet's archive and every replay of one record would otherwise build it again.
:class:`TableStore` keeps each parameter set's built pieces in one ``.npz`` file of a
directory (:meth:`SpeedTable.to_arrays`, no pickles), named by a digest of

* the parameter set (every model input and analysis setting, floats bit-exact), and
* the code that certified it: the physics package's source files and the numpy and scipy
  versions,

so a table is only ever used for the parameter set and code it was certified with; any
change of either simply finds no file.  The file keeps the counts of currents met on the
pieces not built too (:attr:`SpeedTable.currents_met`), so :class:`TableOnDemand`'s rule
adds up across the runs: a piece met by few currents in each of many bags is built once
enough have met it in all.  Pieces depend on the parameter set alone, so a
loaded table answers as the one that was built.  :meth:`TableStore.save` merges what the
file has (another process may have added pieces meanwhile) and replaces it atomically:
readers see the old file or the new one, never part of one.  A file that cannot be read
is reported (:attr:`TableStore.problems`) and treated as absent; the next save replaces
it.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile
from functools import lru_cache
from pathlib import Path

import numpy as np
import scipy

from cable_buoy_ros import physics
from cable_buoy_ros.physics import AnalysisSettings, SpeedTable, SystemParameters, to_mapping

__all__ = ["TableStore", "table_key", "default_store_directory"]

_SUFFIX = ".npz"


@lru_cache(maxsize=1)
def _code_digest() -> str:
    """Digest of what certifies a table: the physics sources and the numerical libraries."""
    digest = hashlib.sha256()
    for path in sorted(Path(physics.__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
    return digest.hexdigest()


def table_key(system: SystemParameters, settings: AnalysisSettings) -> str:
    """The file stem of a parameter set's table: a digest of its every input (floats as
    their exact hexadecimal text) and of the code that certifies the table."""
    items = sorted(to_mapping(system, settings).items())
    text = "\n".join(f"{name}={value.hex() if isinstance(value, float) else value!r}"
                     for name, value in items)
    return hashlib.sha256(f"{_code_digest()}\n{text}".encode()).hexdigest()[:32]


def default_store_directory() -> Path:
    """``$ROS_HOME/cable_buoy_ros/speed_tables`` (``ROS_HOME`` defaults to ``~/.ros``)."""
    ros_home = os.environ.get("ROS_HOME") or os.path.join(os.path.expanduser("~"), ".ros")
    return Path(ros_home) / "cable_buoy_ros" / "speed_tables"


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
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            self.problems.append(f"{path}: unreadable speed table ({exc}), rebuilt")
            return None

    def save(self, table: SpeedTable) -> Path | None:
        """Store ``table``, with the pieces the stored one has that it lacks taken into it
        (:meth:`SpeedTable.merge`), atomically.  Returns the file, or None if it could not
        be written (:attr:`problems` says why)."""
        path = self.path(table.system, table.settings)
        stored = self.load(table.system, table.settings)
        if stored is not None:
            table.merge(stored)
            if table.built_count == stored.built_count and \
                    table.currents_met == stored.currents_met:
                return path                                     # nothing new to keep
        try:
            with tempfile.NamedTemporaryFile(dir=self.directory, prefix=f".{path.stem}.",
                                             suffix=".partial", delete=False) as handle:
                partial = Path(handle.name)
                try:
                    np.savez(handle, **table.to_arrays())
                    handle.flush()
                    os.fsync(handle.fileno())
                    # readable as a plain open() would make it (the workers of a cluster)
                    umask = os.umask(0)
                    os.umask(umask)
                    os.fchmod(handle.fileno(), 0o666 & ~umask)
                except BaseException:
                    handle.close()
                    partial.unlink(missing_ok=True)
                    raise
            os.replace(partial, path)
        except OSError as exc:
            self.problems.append(f"{path}: speed table not stored ({exc})")
            return None
        return path
