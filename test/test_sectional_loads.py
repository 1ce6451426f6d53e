"""
Sectional loads by force summation.

Sectional loads by force summation (:mod:`floating_body_node.core.sectional`), against beam theory,
box hydrostatics, the rigid rows of the equation of motion and the symmetries of head seas.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from floating_body_node.core.case import load_case
from floating_body_node.core.flexible import beam_mass_points, structural_stiffness
from floating_body_node.core.generalized import FORMULATIONS, case_matrix_parts, generalized_mass
from floating_body_node.core.modes import case_modes
from floating_body_node.core.sectional import LOAD_NAMES, section_matrices

from conftest import ROOT

ELASTIC_FILE = ROOT / "config" / "elastic_barge.yaml"
SECTIONS = (-50.0, -25.0, 0.0, 25.0, 50.0)


@pytest.fixture(scope="module")
def elastic():
    return load_case(ELASTIC_FILE)


@pytest.fixture(scope="module")
def matrices(elastic):
    return {f: section_matrices(elastic, SECTIONS, f, surface_panel_size=2.0) for f in FORMULATIONS}


def bow_transform(length: float) -> np.ndarray:
    """
    Check the section modes at the bow, worked by hand.

    The section modes at the bow, ``c = (L/2, 0, z_G)``, as combinations of the rigid modes about G:
    ``e x (r - c) = e x (r - G) + e x (G - c)`` with ``G - c = (-L/2, 0, 0)``; worked by hand.
    """
    t = np.zeros((5, 6))
    t[0, 1] = 1.0                              # F_y: sway
    t[1, 2] = 1.0                              # F_z: heave
    t[2, 3] = 1.0                              # M_x: roll
    t[3, 4], t[3, 2] = 1.0, 0.5 * length       # M_y: pitch + (L/2) heave
    t[4, 5], t[4, 1] = 1.0, -0.5 * length      # M_z: yaw - (L/2) sway
    return t


def test_in_vacuo_beam_vibrating_in_its_mode_has_the_beam_theory_loads(elastic):
    """
    Check the force summation on a free Euler-Bernoulli beam.

    A free Euler-Bernoulli beam (no rotary inertia, no water) vibrating in a bending mode at its
    own frequency: the force summation of the inertia alone, -omega^2 M^s h, must be the beam's
    EI w'' and -EI w''' at every section (both signs fixed by the module docstring).  Torsion,
    exact for a uniform shaft with the real section, likewise gives GJ theta'.
    """
    bare = dataclasses.replace(elastic, structure=dataclasses.replace(elastic.structure, section_radii=(0.0, 0.0)))
    for case, names in ((bare, ("vertical_bending_1", "vertical_bending_2", "horizontal_bending_1",
                                "horizontal_bending_2")), (elastic, ("torsion_1",))):
        modes = case_modes(case)
        mass = generalized_mass(modes, beam_mass_points(case.structure))
        k = structural_stiffness(modes, case.structure)
        mats = section_matrices(case, (-30.0, -12.5, 0.0, 20.0), modes=modes, n_gauss=96)
        for name in names:
            j = [m.name for m in modes].index(name)
            omega2 = k[j, j] / mass[j, j]
            inertia = -omega2 * mats.mass[:, :, j]
            modal = mats.modal[:, :, j]
            scale = np.abs(modal).max(axis=0)
            active = scale > 0
            assert active.sum() == (2 if "bending" in name else 1)
            np.testing.assert_allclose(inertia[:, active], modal[:, active], rtol=0,
                                       atol=1e-6 * scale[active].max(), err_msg=name)


def test_heave_of_the_box_gives_the_aft_buoyancy(elastic, matrices):
    """
    Check the sectional loads of a rigid heave of the box.

    A rigid heave z of the box (hand-worked statics): the aft part of length l gains rho g B l z of
    buoyancy on its bottom, which the forward part must hold down (F_z = rho g B l) with the moment
    rho g B l^2 / 2 about the section; and the stern wall, risen by z, loses rho g z of pressure
    over B T: an axial force rho g B T z acting at mid-draft, T/2 + z_G below the beam axis, whose
    moment the section also carries (- rho g B T (T/2 + z_G)).  Nothing else.  (That end-wall term
    makes the load jump at the stern, from 0 with nothing aft to it just forward of the wall; at the
    bow the bow wall's opposite force cancels it.)

    The new formulation (and the divergence one, whose rigid-rigid pairs are the new ones) gives
    this exactly; the old one, without the second term ``Z ((J_s h_heave) - (J_heave h_s)).n`` over
    the stern wall, misses rho g B T^2 / 2 of the moment at every section inside the hull.
    """
    b, t, z_g = elastic.hull.beam, elastic.hull.draft, elastic.centre_of_gravity[2]
    rho_g = elastic.rho * elastic.g
    for f, mats in matrices.items():
        for s, x in enumerate(SECTIONS):
            aft_length = x + 50.0
            col = mats.stiffness[s, :, 2]
            # the bow wall, in the aft part of the bow section, cancels it
            wall = rho_g * b * t * (t / 2 + z_g) if 0 < aft_length < 100.0 else 0.0
            expected = np.array([0.0, rho_g * b * aft_length, 0.0, rho_g * b * aft_length ** 2 / 2 - wall, 0.0])
            if f == "old" and 0 < aft_length < 100.0:
                expected[3] -= rho_g * b * t ** 2 / 2
            np.testing.assert_allclose(col, expected, rtol=1e-9, atol=1e-6 * rho_g * b * 100.0 ** 2,
                                       err_msg=f"{f}, x = {x}")


def test_loads_at_the_ends_are_the_rigid_rows(elastic, matrices):
    """
    Check the loads at the stern and at the bow.

    Stern: nothing aft, all rows zero.  Bow: the whole hull, so the section rows must be the rigid
    rows of [M] and of C^hs + C^g, mapped to the bow section (bow_transform) -- the equilibrium of
    the free body, whence the loads vanish once the motions solve those rows.
    """
    t = bow_transform(elastic.hull.length)
    for f, mats in matrices.items():
        parts = case_matrix_parts(elastic, f, surface_panel_size=2.0)
        assert np.all(mats.mass[0] == 0) and np.all(mats.stiffness[0] == 0)
        np.testing.assert_allclose(mats.mass[-1], t @ parts.mass[:6], rtol=0,
                                   atol=1e-10 * np.abs(parts.mass).max())
        c = parts.hydrostatic + parts.gravity
        np.testing.assert_allclose(mats.stiffness[-1], t @ c[:6], rtol=0, atol=1e-9 * np.abs(c).max(),
                                   err_msg=f)


def test_a_horizontal_rigid_displacement_loads_nothing_in_the_new_formulation(matrices):
    """
    Check that horizontal motions in still water load no section.

    Still water: surge, sway or yaw of the whole free barge change neither pressure nor weight,
    so no section may feel a load.  The new formulation gives that at every section; the old one
    (no second terms) loads the sections under yaw -- its spurious internal loads.
    """
    horizontal = [0, 1, 5]
    new, old = matrices["new"].stiffness, matrices["old"].stiffness
    scale = np.abs(new).max()
    assert np.abs(new[:, :, horizontal]).max() < 1e-9 * scale
    inner = slice(1, -1)
    assert np.abs(old[inner][:, :, 5]).max() > 1e-4 * scale


def test_old_and_new_differ_only_on_the_rigid_columns(matrices):
    """The second terms of eqs. (17)-(18) act through rigid motions (delta_j) only."""
    d = matrices["new"].stiffness - matrices["old"].stiffness
    assert np.abs(d[..., 6:]).max() == 0.0
    assert np.abs(d[..., :6]).max() > 0.0


def test_load_names_are_the_five_components():
    assert LOAD_NAMES == ("horizontal_shear", "vertical_shear", "torsional_moment",
                          "vertical_bending_moment", "horizontal_bending_moment")
