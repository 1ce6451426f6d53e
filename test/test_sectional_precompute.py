"""
Sectional loads of the elastic barge from a coarse precompute.

Sectional loads of the elastic barge from a coarse precompute: the aft panels' pressures stored by
the BEM run, the loads at the free ends, head-sea symmetry, the beam's modal loads, the rao columns.
"""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.conventions import RIGID_DOF_NAMES
from floating_body_node.core.database import load_database
from floating_body_node.core.errors import FloatingBodyError
from floating_body_node.core.frequency_domain import rao
from floating_body_node.core.sectional import LOAD_NAMES, SectionHydro, sectional_loads

from conftest import ROOT
from test_sectional_loads import bow_transform

pytest.importorskip("capytaine")

ELASTIC_FILE = ROOT / "config" / "elastic_barge.yaml"
SECTIONS = [-50.0, -25.0, 0.0, 25.0, 50.0]


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    """5 m panels, 6 frequencies, 30 deg headings: a few seconds."""
    from floating_body_node.precompute.run import precompute
    path = tmp_path_factory.mktemp("sections") / "elastic_sections.npz"
    precompute(ELASTIC_FILE, path, panel_size=5.0, omega_min=0.2, omega_max=2.2, omega_step=0.4,
               heading_step_deg=30.0, quiet=True)
    return load_database(path)


@pytest.fixture(scope="module")
def formulations(db):
    from floating_body_node.analysis.sectional_plot import formulation_database
    return {f: formulation_database(db, f) for f in ("new", "old", "divergence")}


def test_section_arrays_sum_to_the_global_rigid_rows_at_the_bow(db):
    """
    Check the panel integrals of the bow and stern sections.

    The bow section's aft part is the whole hull (bow wall included): its panel integrals must be
    Capytaine's own forces on the rigid modes, mapped by bow_transform; the stern's must be zero.
    """
    hydro = SectionHydro.from_database(db)
    assert hydro.x.tolist() == SECTIONS and hydro.dof_names == db.dof_names
    t = bow_transform(100.0)
    meta = db.metadata
    for key, full in (("section_added_mass", db.added_mass), ("section_radiation_damping", db.radiation_damping)):
        arr = meta[key]
        assert np.all(arr[:, 0] == 0)
        np.testing.assert_allclose(arr[:, -1], np.einsum("lr,wrj->wlj", t, full[:, :6]), rtol=0,
                                   atol=1e-9 * np.abs(full).max(), err_msg=key)
    np.testing.assert_allclose(meta["section_added_mass_inf"][-1], t @ db.added_mass_inf[:6], rtol=0,
                               atol=1e-9 * np.abs(db.added_mass_inf).max())
    for key, full in (("section_excitation", db.excitation), ("section_froude_krylov", db.froude_krylov)):
        np.testing.assert_allclose(meta[key][:, :, -1], np.einsum("lr,whr->whl", t, full[..., :6]), rtol=0,
                                   atol=1e-9 * np.abs(full).max(), err_msg=key)


@pytest.mark.parametrize("variant", ["new", "old", "divergence", "rigid"])
@pytest.mark.parametrize("heading", [0.0, 120.0, 150.0])
def test_loads_vanish_at_the_free_ends_in_waves(db, formulations, variant, heading):
    """
    Check the equilibrium of the free body.

    Equilibrium of the free body: at the bow (whole hull) inertia, restoring, radiation and wave
    loads cancel; at the stern nothing is aft.  Also for the rigid barge (its 6 modes): the total
    force on the hull equals M xi'' plus the restoring and radiation.
    """
    base = formulations["new" if variant == "rigid" else variant]
    model = base.subset(list(RIGID_DOF_NAMES)) if variant == "rigid" else base
    xi = rao(model, model.omega, heading)
    loads = sectional_loads(model, model.omega, heading, xi, SECTIONS)
    parts = np.stack([loads.inertia, loads.restoring, loads.radiation, loads.wave])
    scale = np.abs(parts).max(axis=(0, 1, 2))                 # per load component, all sections
    # forces against the largest force, moments against the largest moment (in head seas some
    # components are zero up to round-off, and so are their parts)
    scale = np.array([scale[:2].max()] * 2 + [scale[2:].max()] * 3)
    assert np.all(loads.total[:, 0] == 0)
    assert np.all(np.abs(loads.total[:, -1]) <= 1e-9 * scale)
    mid = SECTIONS.index(0.0)
    assert np.abs(loads.total[:, mid, 3]).max() > 1e-2 * scale[3]      # not vacuous: midship VBM


def test_head_seas_load_no_horizontal_bending_nor_torsion(db):
    xi = rao(db, db.omega, 0.0)
    loads = sectional_loads(db, db.omega, 0.0, xi, SECTIONS)
    vertical = np.abs(loads.total[..., [1, 3]]).max()
    assert np.abs(loads.total[..., [0, 2, 4]]).max() < 1e-12 * vertical
    assert np.abs(loads.modal[..., [0, 2, 4]]).max() < 1e-12 * vertical


def test_force_summation_and_modal_loads_agree_to_the_modal_truncation(db):
    """
    Check the midship moments by two independent routes.

    Two independent routes to the midship moments: pressures and inertia on the aft part, and
    EI w'' of the 2 + 2 bending modes.  They differ by what the two modes per plane leave out (and
    by the end walls' eccentric pressure, which no beam mode carries): a few per cent here.
    """
    for heading, q, tol in ((0.0, 3, 0.06), (120.0, 3, 0.06), (120.0, 4, 0.15), (150.0, 4, 0.15)):
        xi = rao(db, db.omega, heading)
        loads = sectional_loads(db, db.omega, heading, xi, [0.0])
        fs, modal = loads.total[:, 0, q], loads.modal[:, 0, q]
        assert np.abs(fs - modal).max() < tol * np.abs(fs).max(), (heading, LOAD_NAMES[q])


def test_long_waves_leave_the_new_formulation_unloaded(formulations):
    """
    Check the horizontal bending moment in waves much longer than the hull.

    In waves much longer than the hull (0.2 rad/s: 1540 m) the barge rides them as a rigid body,
    so its horizontal bending moment tends to zero.  The new formulation's does; the old one keeps a
    spurious moment from the yaw-torsion and yaw-bending restoring its missing second terms leave.
    """
    out = {}
    for f in ("new", "old"):
        model = formulations[f]
        xi = rao(model, model.omega, 120.0)
        loads = sectional_loads(model, model.omega, 120.0, xi, [0.0])
        out[f] = np.abs(loads.total[:, 0, 4])
    peak = out["new"].max()
    assert out["new"][0] < 0.02 * peak
    assert out["old"][0] > 5 * out["new"][0]


def test_rao_table_has_the_sectional_columns(db):
    from floating_body_node.analysis.rao_table import rao_table
    table = rao_table(db, db.omega, 120.0)
    for name in LOAD_NAMES:
        for suffix in ("", "_modal"):
            assert f"{name}{suffix}@x=0_amp" in table and f"{name}{suffix}@x=0_phase_deg" in table
    xi = rao(db, db.omega, 120.0)
    loads = sectional_loads(db, db.omega, 120.0, xi, [25.0])
    table = rao_table(db, db.omega, 120.0, x_sections=[25.0])
    np.testing.assert_allclose(table["horizontal_bending_moment@x=25_amp"], np.abs(loads.total[:, 0, 4]))
    with pytest.raises(FloatingBodyError, match="sections at"):
        rao_table(db, db.omega, 120.0, x_sections=[10.0])


def test_sections_off_the_panel_edges_are_refused(tmp_path):
    from floating_body_node.core.errors import CaseError
    from floating_body_node.precompute.run import precompute
    with pytest.raises(CaseError, match="panel edges"):
        precompute(ELASTIC_FILE, tmp_path / "x.npz", panel_size=5.0, omega_min=1.0, omega_max=1.2,
                   omega_step=0.2, heading_step_deg=180.0, sections=[12.0], quiet=True)


def test_figure_2_is_written(db, tmp_path):
    pytest.importorskip("matplotlib")
    from floating_body_node.analysis.sectional_plot import horizontal_bending_figure
    out = tmp_path / "fig2.png"
    horizontal_bending_figure(db, db.omega, [120.0, 150.0], out)
    assert out.stat().st_size > 10_000


def test_rao_command_writes_the_sectional_columns_and_refuses_a_missing_section(db, tmp_path, capsys):
    from floating_body_node import cli
    from floating_body_node.analysis.rao_table import read_rao_csv
    out = tmp_path / "rao.csv"
    assert cli.main(["rao", "--database", db.source, "--heading", "150", "--omega-min", "0.6",
                     "--omega-max", "1.4", "--omega-step", "0.4", "--sections", "0,-25", "--csv", str(out)]) == 0
    table = read_rao_csv(out)
    assert "vertical_bending_moment@x=-25_amp" in table and "horizontal_bending_moment@x=0_phase_deg" in table
    assert np.all(table["horizontal_bending_moment@x=0_amp"] > 0)
    assert cli.main(["rao", "--database", db.source, "--omega-min", "0.6", "--omega-max", "0.6",
                     "--sections", "10", "--csv", str(out)]) == 2
    assert "sections at x = -50, -25, 0, 25, 50 m" in capsys.readouterr().err
