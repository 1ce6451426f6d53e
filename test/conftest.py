"""Shared fixtures: the reference case and small synthetic databases."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# the message packages' share directories (ros2msg schemas) are found through the ament index
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from floating_body_node.core.case import load_case  # noqa: E402

CASE_FILE = ROOT / "config" / "crane_barge.yaml"
BUNDLED_DB = ROOT / "config" / "crane_barge.npz"


@pytest.fixture(scope="session")
def case():
    """Return the reference crane barge."""
    return load_case(CASE_FILE)


@pytest.fixture(scope="session")
def bundled_db():
    """Return the committed database of the reference case."""
    from floating_body_node.core.database import load_database
    return load_database(BUNDLED_DB)


def make_synthetic_database(case, n_omega: int = 6, n_heading: int = 4):
    """Return a small, physically plausible database of ``case`` without a BEM run (for loader tests)."""
    import numpy as np

    from floating_body_node.core.database import HydroDatabase
    from floating_body_node.core.generalized import case_matrices

    names, mass, stiffness = case_matrices(case)
    n = len(names)
    omega = np.linspace(0.2, 1.2, n_omega)
    heading = np.arange(n_heading) * 360.0 / n_heading
    a_inf = np.zeros((n, n))
    a_inf[:6, :6] = 0.2 * mass[:6, :6]
    added = np.repeat(a_inf[None], n_omega, axis=0)
    damping = np.zeros((n_omega, n, n))
    damping[:, :6, :6] = 0.05 * mass[:6, :6] * omega[:, None, None]
    exc = np.zeros((n_omega, n_heading, n), dtype=complex)
    exc[..., 2] = stiffness[2, 2] * np.exp(-omega[:, None] ** 2 * 3.0 / 9.81)
    return HydroDatabase(names, omega, heading, mass, stiffness, added, damping, a_inf, exc,
                         case.rho, case.g, float("inf"), wetted_dof=np.arange(n) < 6,
                         metadata=case.metadata(), source="<synthetic>")


@pytest.fixture()
def synthetic_db(case):
    """Return a small synthetic database of the reference case."""
    return make_synthetic_database(case)


@pytest.fixture(scope="session")
def radiation(bundled_db):
    """Return the radiation state-space fit of the bundled database (a few seconds, once)."""
    from floating_body_node.core.radiation import fit_database
    db = bundled_db
    return fit_database(db)


@pytest.fixture(scope="session")
def fitted_db(bundled_db, radiation):
    """Return the bundled database with A(omega), B(omega) replaced by the radiation fit's own."""
    db = bundled_db.subset(bundled_db.dof_names)
    db.added_mass, db.radiation_damping = radiation.coefficients(db.omega)
    db.added_mass_inf = radiation.added_mass_inf
    return db


ELASTIC_DB = ROOT / "config" / "elastic_barge.npz"


@pytest.fixture(scope="session")
def elastic_db():
    """Return the committed database of the elastic barge (issue 6): 6 rigid + 5 beam modes, sectional arrays."""
    from floating_body_node.core.database import load_database
    return load_database(ELASTIC_DB)


@pytest.fixture(scope="session")
def elastic_radiation(elastic_db):
    """Return the radiation fit of the elastic barge (about 20 s, once)."""
    from floating_body_node.core.radiation import fit_database
    return fit_database(elastic_db)


@pytest.fixture(scope="session")
def midship_sections(elastic_db):
    """Return the sectional outputs at midship of the elastic barge."""
    from floating_body_node.core.sectional_model import sectional_outputs
    return sectional_outputs(elastic_db, [0.0])
