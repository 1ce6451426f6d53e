"""The elastic barge through the precompute, coarse: flexible modes as Capytaine generalized dofs."""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.database import load_database
from floating_body_node.core.frequency_domain import natural_modes
from floating_body_node.core.generalized import case_matrix_parts

from conftest import ROOT

pytest.importorskip("capytaine")

ELASTIC_FILE = ROOT / "config" / "elastic_barge.yaml"


@pytest.fixture(scope="module")
def coarse_elastic_db(tmp_path_factory):
    """5 m panels, 5 frequencies, 4 headings: about 5 s."""
    from floating_body_node.precompute.run import precompute
    path = tmp_path_factory.mktemp("elastic") / "elastic_coarse.npz"
    precompute(ELASTIC_FILE, path, panel_size=5.0, omega_min=0.8, omega_max=2.4, omega_step=0.4,
               heading_step_deg=90.0, quiet=True)
    return load_database(path)


def test_database_holds_the_flexible_modes(coarse_elastic_db):
    from floating_body_node.core.case import load_case
    db = coarse_elastic_db
    assert db.dof_names[6:] == ["vertical_bending_1", "vertical_bending_2", "horizontal_bending_1",
                                "horizontal_bending_2", "torsion_1"]
    assert np.all(db.wetted_dof)
    parts = case_matrix_parts(load_case(ELASTIC_FILE))
    np.testing.assert_array_equal(db.stiffness, parts.stiffness)
    np.testing.assert_array_equal(db.metadata["structural_stiffness"], parts.structural)
    diag_a = np.diagonal(db.added_mass, axis1=1, axis2=2)[:, 6:]
    diag_b = np.diagonal(db.radiation_damping, axis1=1, axis2=2)[:, 6:]
    assert np.all(diag_a > 0) and np.all(diag_b[:2] > 0)


def test_symmetries_of_the_excitation_hold_for_the_flexible_dofs(coarse_elastic_db):
    """
    Check that the generalized dofs sit on the right faces of the mesh.

    Checks that the generalized dofs sit on the right faces of the symmetric mesh: head seas do
    not excite horizontal bending or torsion; beam seas do not excite the modes odd in x (the
    3-node bending modes and the first torsion mode, which twists bow and stern oppositely).
    """
    db = coarse_elastic_db
    f = np.abs(db.excitation)
    ref = f[..., 6:].max()
    head = db.heading_deg.tolist().index(0.0)
    beam = db.heading_deg.tolist().index(90.0)
    idx = {n: i for i, n in enumerate(db.dof_names)}
    for name in ("horizontal_bending_1", "horizontal_bending_2", "torsion_1"):
        assert f[:, head, idx[name]].max() < 1e-8 * ref
    for name in ("vertical_bending_2", "horizontal_bending_2", "torsion_1"):
        assert f[:, beam, idx[name]].max() < 1e-8 * ref
    assert f[:, head, idx["vertical_bending_1"]].max() > 1e-3 * ref
    assert f[:, beam, idx["horizontal_bending_1"]].max() > 1e-3 * ref


def test_in_water_natural_frequencies_lie_in_the_springing_band(coarse_elastic_db):
    """The issue's requirement on the chosen EI and GJ: 0.8-2.5 rad/s in water."""
    found = {m.label: m.omega for m in natural_modes(coarse_elastic_db)}
    for name in ("vertical_bending_1", "horizontal_bending_1", "torsion_1"):
        assert 0.8 < found[name] < 2.5, (name, found[name])
