"""Locate the package's installed data files (``config/*.yaml``, ``data/*``, package.xml).

setup.py installs them as data files under ``<prefix>/share/cable_buoy_ros/`` (colcon
install space, a pip wheel install into a venv, ``pip install --user``); in the source
checkout the same files sit at the repository root (``config/``, ``data/``), which is
also what an editable install (``pip install -e .``, ``colcon build --symlink-install``)
uses, because editable installs do not copy data files.

Use :func:`share_path` for every such file, e.g. ``share_path("config", "table1.yaml")``.
"""

from __future__ import annotations

import os
from pathlib import Path
import site
import sys

__all__ = ["PACKAGE_NAME", "share_dirs", "share_path"]

PACKAGE_NAME = "cable_buoy_ros"
_PACKAGE_DIR = Path(__file__).resolve().parent


def _source_checkout() -> Path | None:
    """The repository root if this module is imported from a source checkout."""
    root = _PACKAGE_DIR.parent
    if (root / "setup.py").is_file() and (root / "resource" / PACKAGE_NAME).is_file():
        return root
    return None


def share_dirs() -> list[Path]:
    """Candidate ``share/cable_buoy_ros`` directories, in the order they are searched.

    1. the source checkout this module was imported from (editable / source use);
    2. ``<prefix>/share/cable_buoy_ros`` of the prefix this module is installed in
       (``<prefix>/lib/pythonX.Y/site-packages/cable_buoy_ros``: colcon, pip, --user);
    3. every prefix on ``AMENT_PREFIX_PATH`` that registers the package in the ament index;
    4. ``sys.prefix`` and the user base (pip data files of this interpreter).
    """
    candidates: list[Path] = []
    source = _source_checkout()
    if source is not None:
        candidates.append(source)
    for parent in _PACKAGE_DIR.parents:
        share = parent / "share" / PACKAGE_NAME
        if (share / "package.xml").is_file():
            candidates.append(share)
            break
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages"
                       / PACKAGE_NAME).is_file():
            candidates.append(Path(prefix) / "share" / PACKAGE_NAME)
    for prefix in (sys.prefix, site.getuserbase()):
        share = Path(prefix) / "share" / PACKAGE_NAME
        if share.is_dir():
            candidates.append(share)
    unique: list[Path] = []
    for candidate in candidates:
        if candidate not in unique:
            unique.append(candidate)
    return unique


def share_path(*parts: str) -> Path:
    """Path of ``share/cable_buoy_ros/<parts...>``: the first candidate where it exists.

    ``share_path()`` is the share directory itself.  Raises FileNotFoundError, naming
    the directories searched, if no candidate has the file.
    """
    dirs = share_dirs()
    for directory in dirs:
        path = directory.joinpath(*parts)
        if path.exists():
            return path
    wanted = "/".join(("share", PACKAGE_NAME) + parts)
    searched = ", ".join(map(str, dirs)) or "no installed or source copy of the package found"
    raise FileNotFoundError(f"{PACKAGE_NAME} resource {wanted} not found (searched: {searched})")
