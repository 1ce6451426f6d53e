"""
flake8 over the package, as ``ament_flake8`` runs it: the test fails listing every violation.

The configuration is ``[flake8]`` in ``setup.cfg`` (the project's line length, 120).
Files that other work is editing now are left out by name (``EXCLUDED_WHILE_EDITED``)
until that work lands; the list is meant to shrink to nothing.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import ROOT

pytest.importorskip("flake8")

#: What is linted: the package, its tests, its benches and its setup script.
LINTED = ["floating_body_node", "test", "bench", "setup.py"]

#: Files (and folders; ``*`` as in a shell pattern) being edited concurrently elsewhere, linted once
#: that work lands.
EXCLUDED_WHILE_EDITED: list[str] = []


def test_flake8():
    """No flake8 violation in the linted files."""
    exclude = ",".join(str(ROOT / path) for path in EXCLUDED_WHILE_EDITED)
    result = subprocess.run(
        [sys.executable, "-m", "flake8", "--config", str(ROOT / "setup.cfg"),
         "--extend-exclude", exclude, *LINTED],
        cwd=ROOT, capture_output=True, text=True, timeout=300)
    violations = result.stdout.strip().splitlines()
    assert result.returncode == 0 and not violations, (
        f"{len(violations)} flake8 violation(s):\n" + "\n".join(violations) + result.stderr)
