"""
pydocstyle over the package, as ``ament_pep257`` runs it: the test fails listing every violation.

The configuration is ``[pydocstyle]`` in ``setup.cfg``: ament_pep257's default
convention (every check but D100-D107, D203, D212 and D404), every ``.py`` file
including the tests.  Files that other work is editing now are left out by name
(:data:`test_flake8.EXCLUDED_WHILE_EDITED`, the same list) until that work lands.
"""

from __future__ import annotations

import subprocess
import sys
from fnmatch import fnmatch

import pytest

from conftest import ROOT
from test_flake8 import EXCLUDED_WHILE_EDITED, LINTED

pytest.importorskip("pydocstyle")


def _excluded(relative: str) -> bool:
    return any(fnmatch(relative, pattern) or relative.startswith(pattern + "/")
               for pattern in EXCLUDED_WHILE_EDITED)


def _files() -> list[str]:
    files = []
    for target in LINTED:
        path = ROOT / target
        for file in ([path] if path.is_file() else sorted(path.rglob("*.py"))):
            parts = file.relative_to(ROOT).parts
            if any(part.startswith((".", "_")) for part in parts[:-1]):
                continue  # ament_pep257's match-dir: no hidden or private folders
            if not _excluded(file.relative_to(ROOT).as_posix()):
                files.append(file.relative_to(ROOT).as_posix())
    return files


def test_pep257():
    """No pydocstyle violation in the linted files."""
    result = subprocess.run(
        [sys.executable, "-m", "pydocstyle", "--config", str(ROOT / "setup.cfg"), *_files()],
        cwd=ROOT, capture_output=True, text=True, timeout=300)
    report = (result.stdout + result.stderr).strip()
    count = sum(1 for line in report.splitlines() if line.startswith(" "))
    assert result.returncode == 0, f"{count} pydocstyle violation(s):\n{report}"
