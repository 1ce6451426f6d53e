"""
Where the bundled files are: the package share after ``colcon build``, else the source tree.

Among them the databases: :func:`resolve_database` says which file a ``database`` parameter names.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["PACKAGE", "bundled_database", "ensure_ament_prefix", "resolve_database", "share_directory"]

PACKAGE = "floating_body_node"


def ensure_ament_prefix() -> None:
    """
    Put this Python's prefix on ``AMENT_PREFIX_PATH`` when it holds ROS packages and is missing there.

    ROS 2 from PyPI wheels installs the message packages' share directories
    (their ``.msg`` files, which the bag schemas need) into the venv, but
    nothing sets ``AMENT_PREFIX_PATH`` to it unless a colcon workspace is
    sourced.  Without this, a fresh venv's commands would fail on the first bag.
    """
    prefix = sys.prefix
    if not (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages").is_dir():
        return
    current = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in current:
        os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join(current + [prefix])


def share_directory() -> Path:
    """Return the package's share directory (``config/``, ``bags/``), installed or in the source checkout."""
    here = Path(__file__).resolve().parent.parent
    if (here / "config" / "crane_barge.yaml").is_file() and (here / "package.xml").is_file():
        return here  # a source checkout (or an editable install of one)
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory(PACKAGE))
        except (PackageNotFoundError, ValueError, KeyError):
            pass
    except ImportError:
        pass
    raise FileNotFoundError(f"cannot find the share directory of {PACKAGE}: neither an ament index entry "
                            "(set AMENT_PREFIX_PATH) nor a source checkout")


def bundled_database() -> Path:
    """Return the bundled crane-barge database."""
    return share_directory() / "config" / "crane_barge.npz"


def resolve_database(path: str) -> str:
    """
    Return the database file of the ``database`` parameter.

    The parameter is empty, the bundled crane barge; a path to a file; or the name of a file in the
    package's ``config/`` directory (``elastic_barge.npz``).
    """
    if not path:
        return str(bundled_database())
    if not Path(path).exists() and Path(path).name == path:
        try:
            shared = share_directory() / "config" / path
        except FileNotFoundError:
            return path
        if shared.is_file():
            return str(shared)
    return path
