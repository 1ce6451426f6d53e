"""Shared fixtures: the reference case and small synthetic databases."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from floating_body_node.core.case import load_case  # noqa: E402

CASE_FILE = ROOT / "config" / "crane_barge.yaml"
BUNDLED_DB = ROOT / "config" / "crane_barge.npz"


@pytest.fixture(scope="session")
def case():
    """The reference crane barge."""
    return load_case(CASE_FILE)


@pytest.fixture(scope="session")
def bundled_db():
    """The committed database of the reference case."""
    from floating_body_node.core.database import load_database
    return load_database(BUNDLED_DB)
