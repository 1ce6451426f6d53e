"""Generalized inertia (eq. 6) and restoring (eqs. 17-18) against analytic values and the two-body route."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from floating_body_node.core.errors import CaseError
from floating_body_node.core.generalized import (case_matrices, gravity_stiffness, hydrostatic_stiffness)
from floating_body_node.core.hull import box_wetted_surface
from floating_body_node.core.modes import case_modes, mass_model


def analytic_rigid_stiffness(case) -> np.ndarray:
    """Box-barge hydrostatics, rotations about G: C33, C44, C55 (textbook formulas)."""
    rho, g = case.rho, case.g
    L, B, T = case.hull.length, case.hull.beam, case.hull.draft
    V, zB, zG = L * B * T, -T / 2, case.centre_of_gravity[2]
    c = np.zeros((6, 6))
    c[2, 2] = rho * g * L * B
    c[3, 3] = rho * g * (L * B ** 3 / 12 + V * zB) - case.total_mass * g * zG
    c[4, 4] = rho * g * (B * L ** 3 / 12 + V * zB) - case.total_mass * g * zG
    return c


def paper_pendulum_blocks(case):
    """Return the paper's [M] and [c] pendulum rows and columns, typed in, with (x, y, z)_TG = P - G (eq. 6)."""
    m, l, g = case.payload.mass, case.payload.wire_length, case.g
    x, y, z = case.payload.position - np.asarray(case.centre_of_gravity)
    M = np.zeros((8, 8))
    M[0, 6], M[1, 7] = -l * m, l * m
    M[3, 7], M[4, 6] = -l * m * z, -l * m * z
    M[5, 6], M[5, 7] = l * m * y, l * m * x
    M[6, 6] = M[7, 7] = l ** 2 * m
    M[6, :6], M[7, :6] = M[:6, 6], M[:6, 7]
    C = np.zeros((8, 8))
    C[3, 7] = C[4, 6] = g * l * m
    C[6, 4] = C[6, 6] = g * l * m
    C[7, 3] = C[7, 7] = g * l * m
    return M, C


def test_rigid_restoring_equals_box_hydrostatics(case):
    _, _, C = case_matrices(case)
    expected = analytic_rigid_stiffness(case)
    scale = np.abs(expected).max()
    for i, j in [(2, 2), (3, 3), (4, 4)]:
        assert C[i, j] == pytest.approx(expected[i, j], rel=1e-3)
    # everything else of the rigid block vanishes for a symmetric box with G above B
    off = C[:6, :6].copy()
    for i in (2, 3, 4):
        off[i, i] = 0.0
    assert np.abs(off).max() < 1e-12 * scale


def test_rigid_restoring_for_an_off_centre_crane_tip(case):
    """Moving the payload changes C only through the gravity of the mass points (zG stays)."""
    moved = dataclasses.replace(case, payload=dataclasses.replace(case.payload, crane_tip=(-20.0, -10.0, 40.0)))
    _, _, C = case_matrices(moved)
    np.testing.assert_allclose(C[:6, :6], case_matrices(case)[2][:6, :6], rtol=0, atol=1e-6)


def test_rigid_mass_is_classical(case):
    _, M, _ = case_matrices(case)
    m = case.total_mass
    k = np.asarray(case.radii_of_gyration)
    np.testing.assert_allclose(M[:6, :6], np.diag([m, m, m, *(m * k ** 2)]), rtol=1e-12, atol=1e-6)


def test_pendulum_blocks_reproduce_the_paper(case):
    _, M, C = case_matrices(case)
    M_paper, C_paper = paper_pendulum_blocks(case)
    np.testing.assert_allclose(M[:, 6:], M_paper[:, 6:], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(M[6:, :], M_paper[6:, :], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(C[:, 6:], C_paper[:, 6:], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(C[6:, :], C_paper[6:, :], rtol=1e-12, atol=1e-6)


def test_generalized_route_equals_two_body_route(case):
    """(c): barge and payload as two bodies, exact energies linearized (sympy), give the same 8x8."""
    from floating_body_node.core.multibody import TwoBodyCraneBarge, two_body_matrices
    two_body = TwoBodyCraneBarge(
        length=case.hull.length, beam=case.hull.beam, draft=case.hull.draft,
        total_mass=case.total_mass, centre_of_gravity=case.centre_of_gravity,
        radii_of_gyration=case.radii_of_gyration, payload_mass=case.payload.mass,
        crane_tip=case.payload.crane_tip, wire_length=case.payload.wire_length, rho=case.rho, g=case.g)
    M_old, C_old = two_body_matrices(two_body)
    _, M, C = case_matrices(case)
    np.testing.assert_allclose(M, M_old, rtol=0, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(C, C_old, rtol=0, atol=1e-12 * np.abs(C).max())


def test_pendulum_alone_swings_at_sqrt_g_over_l(case):
    _, M, C = case_matrices(case)
    for k in (6, 7):
        assert np.sqrt(C[k, k] / M[k, k]) == pytest.approx(np.sqrt(case.g / case.payload.wire_length), rel=1e-12)


def test_condensed_roll_stiffness_has_the_payload_at_the_tip(case):
    """Free pendulum, static condensation: the payload weight acts at the crane tip, not at P."""
    _, _, C = case_matrices(case)
    r, p = [3, 4], [6, 7]
    condensed = C[np.ix_(r, r)] - C[np.ix_(r, p)] @ np.linalg.solve(C[np.ix_(p, p)], C[np.ix_(p, r)])
    mp, g = case.payload.mass, case.g
    shift = mp * g * (case.payload.crane_tip[2] - case.payload.position[2])
    expected = analytic_rigid_stiffness(case)[3:5, 3:5] - shift * np.eye(2)
    np.testing.assert_allclose(condensed, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())


def test_old_formulation_differs_by_the_second_terms_only(case):
    """Without the Kronecker-delta terms, the pendulum rows pick up spurious rigid couplings."""
    modes, elements = case_modes(case), mass_model(case)
    surface = box_wetted_surface(case.hull)
    c_new = gravity_stiffness(modes, elements, case.g, "new")
    c_old = gravity_stiffness(modes, elements, case.g, "old")
    diff = c_new - c_old
    mp, g = case.payload.mass, case.g
    # second term of eq. (18) for i = pendulum_alpha, j = surge: m g ((J_j h_i) - (J_i h_j)).k = m g
    assert diff[6, 0] == pytest.approx(mp * g, rel=1e-12)
    assert np.abs(diff[:, 6:]).max() == 0.0          # no second term for a generalized j
    h_new = hydrostatic_stiffness(modes, surface, case.rho, g, "new")
    h_old = hydrostatic_stiffness(modes, surface, case.rho, g, "old")
    # The body-frame parts are not the classical ones (buoyancy and weight both
    # tilt with pitch: C15^hs = rho g V, C15^g = -m g); their sum is.
    assert h_new[0, 4] == pytest.approx(case.rho * g * case.hull.displaced_volume, rel=1e-12)
    assert c_new[0, 4] == pytest.approx(-case.total_mass * g, rel=1e-12)
    np.testing.assert_allclose((h_new + c_new)[:6, :6], analytic_rigid_stiffness(case), rtol=1e-3,
                               atol=1e-12 * abs(h_new).max())
    # For rigid j the Z terms of eq. (17) and its second term cancel exactly, so
    # on this symmetric box the old formulation only changes the pendulum rows.
    total_diff = (h_new + c_new) - (h_old + c_old)
    assert np.abs(total_diff[:6, :]).max() < 1e-12 * np.abs(h_new).max()
    # the second terms on the pendulum rows, by hand: m g ((J_j h_i) - (J_i h_j)).k at P
    wire = case.payload.wire_length
    x, y, z = case.payload.position - np.asarray(case.centre_of_gravity)
    expected = mp * g * np.array([[1, 0, 0, 0, wire + z, -y, 0, 0],
                                  [0, -1, 0, wire + z, 0, -x, 0, 0]])
    np.testing.assert_allclose(total_diff[6:], expected, rtol=1e-12, atol=1e-9 * np.abs(expected).max())


def test_the_restoring_is_symmetric_for_the_crane_barge(case):
    _, _, C = case_matrices(case)
    np.testing.assert_allclose(C, C.T, atol=1e-12 * np.abs(C).max())


def test_out_of_equilibrium_case_is_refused(case):
    heavy = dataclasses.replace(case, total_mass=case.total_mass * 1.1)
    with pytest.raises(CaseError, match="not in equilibrium"):
        case_matrices(heavy)
    off = dataclasses.replace(case, centre_of_gravity=(1.0, 0.0, 1.0))
    with pytest.raises(CaseError, match="centre of"):
        case_matrices(off)


def test_capytaine_rigid_hydrostatics_agree(case):
    """A second method: Capytaine's own hydrostatic stiffness of the rigid hull (payload fixed)."""
    cpt = pytest.importorskip("capytaine")
    hull = cpt.mesh_parallelepiped(size=(case.hull.length, case.hull.beam, case.hull.draft),
                                   center=(0, 0, -case.hull.draft / 2), resolution=(50, 60, 6),
                                   missing_sides={"top"})
    body = cpt.FloatingBody(mesh=hull, dofs=cpt.rigid_body_dofs(rotation_center=case.centre_of_gravity),
                            center_of_mass=case.centre_of_gravity, mass=case.total_mass)
    k = np.asarray(body.compute_hydrostatic_stiffness(rho=case.rho, g=case.g))
    _, _, C = case_matrices(case)
    # Capytaine integrates with one point per panel (the midpoint rule): its
    # waterplane inertias are short by exactly I / n^2 with n panels across.
    L, B, rho_g = case.hull.length, case.hull.beam, case.rho * case.g
    k[3, 3] += rho_g * L * B ** 3 / 12 / 60 ** 2
    k[4, 4] += rho_g * B * L ** 3 / 12 / 50 ** 2
    np.testing.assert_allclose(C[2:5, 2:5], k[2:5, 2:5], rtol=1e-9, atol=1e-9 * np.abs(k).max())
