"""Restoring of the elastic barge: eqs. (17)-(18) new and old, and Newman's divergence formula."""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.case import load_case
from floating_body_node.core.flexible import beam_mass_points
from floating_body_node.core.generalized import case_matrix_parts, gravity_stiffness, hydrostatic_stiffness
from floating_body_node.core.hull import SurfaceQuadrature, box_wetted_surface
from floating_body_node.core.modes import HULL, case_modes

from conftest import ROOT
from test_generalized_matrices import analytic_rigid_stiffness

ELASTIC_FILE = ROOT / "config" / "elastic_barge.yaml"
FORMULATIONS = ("new", "old", "divergence")


@pytest.fixture(scope="module")
def elastic():
    return load_case(ELASTIC_FILE)


@pytest.fixture(scope="module")
def parts(elastic):
    return {f: case_matrix_parts(elastic, f) for f in FORMULATIONS}


def directional_derivative(mode, points, direction, eps=1e-6):
    """``(J h)`` as ``d/de h(x + e d)`` by central differences: no use of the mode's Jacobian."""
    return (mode.displacement(points + eps * direction, HULL)
            - mode.displacement(points - eps * direction, HULL)) / (2 * eps)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_rigid_block_is_the_exact_box_hydrostatics(elastic, parts, formulation):
    c = parts[formulation].hydrostatic + parts[formulation].gravity
    expected = analytic_rigid_stiffness(elastic)
    np.testing.assert_allclose(c[:6, :6], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())


def test_old_minus_new_is_the_second_terms_term_by_term(elastic, parts):
    """
    Check the Kronecker-delta terms of eqs. (17) and (18) by finite differences.

    The Kronecker-delta terms of eqs. (17) and (18), evaluated here with finite-difference
    directional derivatives of the displacement fields instead of the modes' Jacobians.
    """
    modes = case_modes(elastic)
    n = len(modes)
    rigid = np.array([m.is_rigid for m in modes])
    surface = box_wetted_surface(elastic.hull, 1.0)          # the quadrature of case_matrix_parts
    z = surface.points[:, 2]
    rho_g = elastic.rho * elastic.g
    hs = np.zeros((n, n))
    grav = np.zeros((n, n))
    points = np.array([el.centroid for el in beam_mass_points(elastic.structure)])
    masses = np.array([el.mass for el in beam_mass_points(elastic.structure)])
    for i, mi in enumerate(modes):
        for j, mj in enumerate(modes):
            if not rigid[j]:
                continue
            hi, hj = mi.displacement(surface.points, HULL), mj.displacement(surface.points, HULL)
            ji_hj = directional_derivative(mi, surface.points, hj)
            jj_hi = directional_derivative(mj, surface.points, hi)
            hs[i, j] = rho_g * surface.weights @ (z * np.einsum("na,na->n", ji_hj - jj_hi, surface.normals))
            hi, hj = mi.displacement(points, HULL), mj.displacement(points, HULL)
            ji_hj = directional_derivative(mi, points, hj)
            jj_hi = directional_derivative(mj, points, hi)
            grav[i, j] = elastic.g * masses @ (jj_hi[:, 2] - ji_hj[:, 2])
    new, old = parts["new"], parts["old"]
    scale = np.abs(new.hydrostatic).max()
    np.testing.assert_allclose(new.hydrostatic - old.hydrostatic, hs, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(new.gravity - old.gravity, grav, rtol=0, atol=1e-9 * scale)
    # not vacuous: the flexible rows carry second terms of the size of the couplings themselves
    assert np.abs(hs[6:, :6]).max() > 1e9 and np.abs(grav[6:, :6]).max() > 1e9
    assert np.all(old.structural == new.structural)


def test_horizontal_rigid_motions_restore_nothing_in_the_new_formulation(parts):
    """
    Check that surge, sway and yaw have no restoring.

    Surge, sway and yaw move the barge in the horizontal plane, where pressure and weight are
    unchanged: their columns of C must vanish.  The new formulation gives that; the old one puts
    spurious terms on the bending and torsion rows (horizontal bending and torsion against yaw).
    """
    names = parts["new"].names
    horizontal = [names.index(k) for k in ("surge", "sway", "yaw")]
    c_new = parts["new"].hydrostatic + parts["new"].gravity
    c_old = parts["old"].hydrostatic + parts["old"].gravity
    scale = np.abs(c_new).max()
    assert np.abs(c_new[:, horizontal]).max() < 1e-8 * scale
    t, yaw = names.index("torsion_1"), names.index("yaw")
    assert abs(c_old[t, yaw]) > 1e-3 * scale


def test_new_formulation_is_symmetric_between_rigid_and_flexible_modes(parts):
    c = parts["new"].hydrostatic + parts["new"].gravity
    scale = np.abs(c).max()
    np.testing.assert_allclose(c[6:, :6], c[:6, 6:].T, rtol=0, atol=1e-8 * scale)
    c_old = parts["old"].hydrostatic + parts["old"].gravity
    assert np.abs(c_old[6:, :6] - c_old[:6, 6:].T).max() > 1e-3 * scale


def test_divergence_formula_is_capytaines(elastic):
    """
    Our Newman term against Capytaine's compute_hydrostatic_stiffness(divergence=) on its own mesh.

    Capytaine 3.0.0 cannot mix its rigid dof objects with array dofs in that function (it
    multiplies the normals by the dof object), so every dof, rigid ones included, is given as an
    array; Capytaine then uses Newman's formula for all pairs, and only the pairs with a flexible
    mode are compared (for rigid pairs both use the exact hydrostatics instead).
    """
    cpt = pytest.importorskip("capytaine")
    modes = case_modes(elastic)
    mesh = cpt.mesh_parallelepiped(size=(elastic.hull.length, elastic.hull.beam, elastic.hull.draft),
                                   center=(0, 0, -elastic.hull.draft / 2), resolution=(40, 12, 3),
                                   missing_sides={"top"})
    centres = np.asarray(mesh.faces_centers)
    dofs = {m.name: m.displacement(centres, HULL) for m in modes}
    divergence = {m.name: np.trace(m.gradient(centres, HULL), axis1=1, axis2=2) for m in modes}
    body = cpt.FloatingBody(mesh=mesh, dofs=dofs, center_of_mass=elastic.centre_of_gravity,
                            mass=elastic.total_mass)
    k = np.asarray(body.compute_hydrostatic_stiffness(divergence=divergence, rho=elastic.rho, g=elastic.g))
    one_point = SurfaceQuadrature(centres, np.asarray(mesh.faces_normals), np.asarray(mesh.faces_areas))
    ours = hydrostatic_stiffness(modes, one_point, elastic.rho, elastic.g, "divergence")
    scale = np.abs(ours).max()
    np.testing.assert_allclose(ours[6:], k[6:], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(ours[:, 6:], k[:, 6:], rtol=0, atol=1e-12 * scale)


def test_divergence_formula_equals_the_old_formulation(elastic):
    """
    Check Newman's formula against the old eq. (17).

    Newman's formula and the old eq. (17) are different integrands with the same integral (the
    paper's remark that [2] found one formulation by several methods): they agree to quadrature
    accuracy, the difference falling as the 4th power of the panel size.
    """
    modes = case_modes(elastic)
    residual = []
    for panel in (2.0, 1.0):
        surface = box_wetted_surface(elastic.hull, panel)
        c_div = hydrostatic_stiffness(modes, surface, elastic.rho, elastic.g, "divergence")
        c_old = hydrostatic_stiffness(modes, surface, elastic.rho, elastic.g, "old")
        flexible = np.zeros_like(c_div, dtype=bool)
        flexible[6:, :] = flexible[:, 6:] = True
        residual.append(np.abs((c_div - c_old)[flexible]).max() / np.abs(c_old).max())
    assert residual[1] < 1e-9
    assert residual[0] / residual[1] == pytest.approx(16.0, rel=0.1)
    # and the gravity parts coincide by construction (eq. (18) first term)
    elements = beam_mass_points(elastic.structure)
    np.testing.assert_array_equal(gravity_stiffness(modes, elements, elastic.g, "divergence")[6:],
                                  gravity_stiffness(modes, elements, elastic.g, "old")[6:])
