"""Where the bundled files are: the package share after ``colcon build``, else the source tree."""

from __future__ import annotations

from pathlib import Path

PACKAGE = "floating_body_node"


def share_directory() -> Path:
    """The package's share directory (``config/``, ``bags/``), installed or in the source checkout."""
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
    """The bundled crane-barge database."""
    return share_directory() / "config" / "crane_barge.npz"
