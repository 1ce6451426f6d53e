"""Flexible hull modes of the elastic barge: shapes, Jacobians, generalized mass (eq. 6) and [K] (eq. 5)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from floating_body_node.core.case import case_from_dict, load_case
from floating_body_node.core.errors import CaseError
from floating_body_node.core.flexible import (BendingShape, TorsionShape, beam_mass_points, beam_modes,
                                              structural_stiffness)
from floating_body_node.core.generalized import case_matrix_parts, generalized_mass
from floating_body_node.core.modes import HULL, rigid_modes

from conftest import ROOT

ELASTIC_FILE = ROOT / "config" / "elastic_barge.yaml"

#: Free-free Euler-Bernoulli eigenvalues beta_n L, from the tables (Blevins, Formulas for natural
#: frequency and mode shape, table 8-1), typed in: not computed by the code under test.
BETA_L_TABLE = (4.73004074, 7.85320462)


@pytest.fixture(scope="module")
def elastic():
    return load_case(ELASTIC_FILE)


@pytest.fixture(scope="module")
def parts(elastic):
    return case_matrix_parts(elastic)


def test_elastic_case_has_the_crane_barge_hull_mass_and_g(elastic, case):
    assert elastic.hull == case.hull and elastic.total_mass == case.total_mass
    assert elastic.centre_of_gravity == case.centre_of_gravity and elastic.payload is None
    beam = elastic.structure
    assert beam.mass_per_length * beam.length == pytest.approx(elastic.total_mass, rel=1e-15)
    assert beam.axis == (0.0, 1.0)


def test_radii_of_a_non_uniform_beam_are_refused(case):
    data = yaml.safe_load(ELASTIC_FILE.read_text())
    data["mass"]["radii_of_gyration"] = [11.0, 28.0, 29.0]     # the crane barge's: L/sqrt(12) > 28
    with pytest.raises(CaseError, match="uniform mass per length"):
        case_from_dict(data, "elastic")
    data = yaml.safe_load(ELASTIC_FILE.read_text())
    del data["structure"]["gj"]
    with pytest.raises(CaseError, match="gj"):
        case_from_dict(data, "elastic")


@pytest.mark.parametrize("n, nodes", [(1, 2), (2, 3)])
def test_bending_shapes_are_free_free(n, nodes):
    length = 100.0
    w = BendingShape(n, length)
    ends = np.array([-length / 2, length / 2])
    scale = w.beta ** 2                      # compare w'' and w''' with what a unit-amplitude mode has
    assert np.abs(w(ends, 2)).max() < 1e-9 * scale and np.abs(w(ends, 3)).max() < 1e-9 * scale * w.beta
    assert w(np.array([length / 2]))[0] == pytest.approx(1.0, rel=1e-14)
    x = np.linspace(-length / 2, length / 2, 2001)
    assert np.count_nonzero(np.diff(np.sign(w(x))) != 0) == nodes
    assert w.beta * length == pytest.approx(BETA_L_TABLE[n - 1], abs=1e-7)
    # derivatives against finite differences of the shape itself
    h = 1e-4
    for order in (1, 2, 3):
        fd = (w(x + h, order - 1) - w(x - h, order - 1)) / (2 * h)
        np.testing.assert_allclose(w(x, order), fd, atol=1e-6 * w.beta ** order)


def _central_difference_tolerance(mode, points: np.ndarray, h: float) -> float:
    """
    Return the error bound of ``(f(x + h) - f(x - h)) / 2h`` for the displacements of ``mode`` at ``points``.

    ``|fd - f'| <= h^2 / 6 max|f'''| + 2 delta / h``: the truncation of the scheme, then the rounding
    ``delta`` of one evaluation of ``f``.  Both follow from the shape's own scales, not from the code
    under test: a bending shape ``cosh + cos - sigma (sinh + sin)`` of wavenumber ``beta`` sums terms
    of up to ``T = scale (cosh(beta L) + 1) (1 + sigma)``, which cancel (the rounding is a few ulps of
    ``T``, not of the result); a torsion shape is a cosine of wavenumber ``k``.  The displacements are
    the shape and its slope times the lever ``|c - c_a|``, so their k-th derivatives along x are
    bounded by ``T beta^k (1 + R beta)``, with ``R`` the largest lever at the points.
    """
    shape = mode.shape
    eps = np.finfo(float).eps
    lever = np.abs(points[:, 1:] - np.asarray(mode.axis)).max()
    if isinstance(shape, BendingShape):
        bl = shape.beta * shape.length
        beta = shape.beta
        terms = (abs(shape.scale) * (np.cosh(bl) + 1.0) * (1.0 + abs(shape.sigma))
                 + abs(shape.rotation) * shape.length)
    else:
        beta, terms = shape.k, 1.0
    bound = terms * (1.0 + lever * beta)                  # times beta^k for the k-th derivative
    truncation = h ** 2 / 6.0 * beta ** 3 * bound
    # a few ulps of the four terms summed, and half an ulp of the argument x + h (|x| up to L / 2)
    # times the slope
    delta = 4 * eps * bound + 0.5 * eps * (0.5 * shape.length) * beta * bound
    return truncation + 2.0 * delta / h


def test_mode_jacobians_are_the_gradients_of_the_displacements(elastic):
    """
    [grad h] (eqs. 12-14) against central differences of h, at points of the hull and inside it.

    The tolerance is the difference scheme's own error bound (:func:`_central_difference_tolerance`,
    about 1e-7 at h = 1e-5 for the second bending modes); a wrong term of the Jacobian is off by the
    order of the slope itself (1e-2), which the bound must be far below (asserted).
    """
    rng = np.random.default_rng(0)
    pts = rng.uniform([-50, -15, -6], [50, 15, 4], size=(200, 3))
    h = 1e-5
    for mode in beam_modes(elastic.structure):
        jac = mode.gradient(pts, HULL)
        tol = _central_difference_tolerance(mode, pts, h)
        assert tol < 1e-3 * np.abs(jac).max(), f"{mode.name}: a bound of {tol:.2g} could not tell a wrong Jacobian"
        for b in range(3):
            e = np.zeros(3)
            e[b] = h
            fd = (mode.displacement(pts + e, HULL) - mode.displacement(pts - e, HULL)) / (2 * h)
            np.testing.assert_allclose(jac[:, :, b], fd, rtol=0, atol=tol, err_msg=f"{mode.name}, d/dx_{b}")


def test_rigid_block_of_the_mass_is_classical(elastic, parts):
    m, k = elastic.total_mass, np.asarray(elastic.radii_of_gyration)
    np.testing.assert_allclose(parts.mass[:6, :6], np.diag([m, m, m, *(m * k ** 2)]),
                               rtol=1e-6, atol=1e-9 * m)


def test_flexible_modes_are_mass_orthogonal_to_the_rigid_modes_and_to_each_other(parts):
    mass = parts.mass
    scale = np.sqrt(np.outer(np.diag(mass), np.diag(mass)))
    rel = np.abs(mass) / scale
    assert rel[:6, 6:].max() < 1e-12
    off = rel[6:, 6:] - np.eye(rel.shape[0] - 6)
    assert np.abs(off).max() < 1e-12


def test_the_3_node_modes_need_their_rigid_correction(elastic):
    """Without the added rotation, the 3-node vertical mode couples to pitch through rotary inertia."""
    beam = elastic.structure
    modes = rigid_modes(elastic.centre_of_gravity) + beam_modes(beam)
    raw = dataclasses.replace(modes[7], shape=BendingShape(2, beam.length))
    mass = generalized_mass(modes[:6] + [raw], beam_mass_points(beam))
    r_z = beam.section_radii[1]
    # - m' r_z^2 [w]_ends, [w]_ends = 2 for the unit-bow 3-node mode
    assert mass[4, 6] == pytest.approx(-beam.mass_per_length * r_z ** 2 * 2.0, rel=1e-10)


def test_structural_stiffness_is_the_strain_energy(elastic, parts):
    """Analytic [K] against a quadrature of EI w''^2 and GJ theta'^2 along the beam."""
    beam = elastic.structure
    modes = beam_modes(beam)
    x, wq = np.polynomial.legendre.leggauss(200)
    x, wq = 0.5 * beam.length * x, 0.5 * beam.length * wq
    # curvature and twist read off the Jacobians of the 3-D fields: J_xx = -(z - z_a) w'' - (y - y_a) v'',
    # J_zy = theta; a unit step in z or y gives -w'' or -v'', a central difference in x gives theta'
    on_axis = np.column_stack([x, np.zeros_like(x), np.full_like(x, beam.axis[1])])
    dx = 1e-4

    def strains(mode):
        jxx = lambda p: mode.gradient(p, HULL)[:, 0, 0]  # noqa: E731
        jzy = lambda p: mode.gradient(p, HULL)[:, 2, 1]  # noqa: E731
        w2 = jxx(on_axis) - jxx(on_axis + [0, 0, 1])
        v2 = jxx(on_axis) - jxx(on_axis + [0, 1, 0])
        twist = (jzy(on_axis + [dx, 0, 0]) - jzy(on_axis - [dx, 0, 0])) / (2 * dx)
        return w2, v2, twist

    s = [strains(m) for m in modes]
    energy = np.array([[wq @ (beam.ei_vertical * si[0] * sj[0] + beam.ei_horizontal * si[1] * sj[1]
                              + beam.gj * si[2] * sj[2]) for sj in s] for si in s])
    k = parts.structural[6:, 6:]
    np.testing.assert_allclose(k, energy, rtol=1e-6, atol=1e-9 * np.abs(k).max())
    assert np.all(parts.structural[:6] == 0) and np.all(parts.structural[:, :6] == 0)


def test_in_vacuo_frequencies_are_the_analytic_beam_ones(elastic, parts):
    """Euler-Bernoulli beta_n L (without rotary inertia) and pi/L sqrt(GJ/I_p) from [K] and [M]."""
    beam = elastic.structure
    bare = dataclasses.replace(beam, section_radii=(0.0, 0.0))    # no rotary inertia: Euler-Bernoulli
    modes = beam_modes(bare)
    mass = generalized_mass(modes, beam_mass_points(bare))
    k = structural_stiffness(modes, bare)
    omega = np.sqrt(np.diag(k)[:4] / np.diag(mass)[:4])   # torsion has no inertia without the section
    m1 = beam.mass_per_length
    for idx, ei in ((0, beam.ei_vertical), (1, beam.ei_vertical), (2, beam.ei_horizontal), (3, beam.ei_horizontal)):
        beta_l = beam.length * (omega[idx] ** 2 * m1 / ei) ** 0.25
        assert beta_l == pytest.approx(BETA_L_TABLE[idx % 2], abs=1e-7)
    # torsion with the real section (its polar inertia m' (r_y^2 + r_z^2)), from the full case matrices
    i_p = m1 * (beam.section_radii[0] ** 2 + beam.section_radii[1] ** 2)
    t = parts.names.index("torsion_1")
    assert np.sqrt(parts.structural[t, t] / parts.mass[t, t]) == pytest.approx(
        np.pi / beam.length * np.sqrt(beam.gj / i_p), rel=1e-12)
    assert i_p == pytest.approx(m1 * 11.0 ** 2, rel=1e-5)       # the roll radius of gyration


def test_torsion_shape_is_free_free():
    t = TorsionShape(1, 100.0)
    assert abs(t(np.array([-50.0, 50.0]), 1)).max() < 1e-15 and t(np.array([50.0]))[0] == pytest.approx(1.0)
