"""
Tests of floating_body_node.core.multibody against independent hand values.

Reference case: box barge L=100 m, B=30 m, D=6 m, m=18.45e6 kg (= rho L B D),
G=(0, 0, 1) m, radii of gyration (11, 28, 29) m about G, payload m_p=4e5 kg on
a 25 m wire from the crane tip T=(30, 12, 45) m, so it hangs at
P=(30, 12, 20) m; rho=1025 kg/m^3, g=9.81 m/s^2.

Hand derivation of the mass-matrix coupling terms (linear kinematics at rest)
---------------------------------------------------------------------------
With r = P - G, small barge rotation theta = (roll, pitch, yaw) about G and the
wire angles (alpha about barge y, gamma about barge x), the payload velocity is

    v_p = t' + theta' x r + (-l alpha', +l gamma', 0).

Because G is the CG of the whole system with the payload at P, the barge +
payload-at-P terms give exactly the rigid-body block diag(m, m, m, I_G).  The
remaining cross terms come from m_p (t' + theta' x r) . (-l alpha', l gamma', 0):

    t' . w          -> -m_p l surge'.alpha'  + m_p l sway'.gamma'
                       => M17 = -m_p l,  M28 = +m_p l
    (theta' x r)_x = pitch' r_z - yaw' r_y,   times -l alpha'
                       => M57 = -m_p l r_z,  M67 = +m_p l r_y
    (theta' x r)_y = yaw' r_x - roll' r_z,    times +l gamma'
                       => M68 = +m_p l r_x,  M48 = -m_p l r_z
    |w|^2 m_p / 2   => M77 = M88 = m_p l^2,  M78 = 0.

Hand stiffness
--------------
C33 = rho g L B; C44 = rho g (L B^3/12 + V z_B) - m g z_G and
C55 = rho g (B L^3/12 + V z_B) - m g z_G with z_B = -D/2 (payload counted at P
as if fixed); the pendulum adds C48 = C88 = m_p g l and C57 = C77 = m_p g l
(the potential m_p g l [cos(roll) - cos(roll + gamma)] in the roll/gamma plane).
Condensing gamma out: C44 - C48^2/C88 = C44 - m_p g l, i.e. the payload acting
at the crane tip: rho g (I_wp + V z_B) - g (m_b z_Gb + m_p z_T).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from floating_body_node.core.multibody import (
    TwoBodyCraneBarge,
    fixed_payload_matrices,
    two_body_matrices,
)

L, B, D = 100.0, 30.0, 6.0
RHO, G_ACC = 1025.0, 9.81
M_TOT = 18_450_000.0
XG, YG, ZG = 0.0, 0.0, 1.0
KXX, KYY, KZZ = 11.0, 28.0, 29.0
M_P = 400_000.0
XT, YT, ZT = 30.0, 12.0, 45.0
WIRE = 25.0
XP, YP, ZP = XT, YT, ZT - WIRE  # (30, 12, 20)

VOL = L * B * D
Z_B = -D / 2.0

RTOL = 1e-12


@pytest.fixture(scope="module")
def case() -> TwoBodyCraneBarge:
    return TwoBodyCraneBarge(
        length=L, beam=B, draft=D, total_mass=M_TOT,
        centre_of_gravity=(XG, YG, ZG), radii_of_gyration=(KXX, KYY, KZZ),
        payload_mass=M_P, crane_tip=(XT, YT, ZT), wire_length=WIRE,
        rho=RHO, g=G_ACC,
    )


@pytest.fixture(scope="module")
def matrices(case):
    return two_body_matrices(case)


def test_shapes_and_symmetry(matrices, case):
    M, C = matrices
    assert M.shape == (8, 8) and C.shape == (8, 8)
    np.testing.assert_array_equal(M, M.T)
    np.testing.assert_array_equal(C, C.T)
    # Mass matrix of a physical system is positive definite.
    assert np.all(np.linalg.eigvalsh(M) > 0.0)
    Mf, Cf = fixed_payload_matrices(case)
    assert Mf.shape == (6, 6) and Cf.shape == (6, 6)


def test_mass_matrix_hand_values(matrices):
    M, _ = matrices
    wire = WIRE
    rx, ry, rz = XP - XG, YP - YG, ZP - ZG
    expected = np.zeros((8, 8))
    expected[0, 0] = expected[1, 1] = expected[2, 2] = M_TOT
    expected[3, 3] = M_TOT * KXX**2
    expected[4, 4] = M_TOT * KYY**2
    expected[5, 5] = M_TOT * KZZ**2
    expected[6, 6] = expected[7, 7] = M_P * wire**2
    expected[0, 6] = -M_P * wire          # M17
    expected[1, 7] = +M_P * wire          # M28
    expected[3, 7] = -M_P * wire * rz     # M48
    expected[4, 6] = -M_P * wire * rz     # M57
    expected[5, 6] = +M_P * wire * ry     # M67
    expected[5, 7] = +M_P * wire * rx     # M68
    expected = np.triu(expected) + np.triu(expected, 1).T
    np.testing.assert_allclose(M, expected, rtol=RTOL, atol=1e-6)
    # Spot-check the numbers themselves.
    assert M[0, 6] == pytest.approx(-1.0e7)
    assert M[3, 7] == pytest.approx(-1.9e8)
    assert M[5, 6] == pytest.approx(1.2e8)
    assert M[5, 7] == pytest.approx(3.0e8)


def test_stiffness_matrix_hand_values(matrices):
    _, C = matrices
    mpgl = M_P * G_ACC * WIRE
    c33 = RHO * G_ACC * L * B
    c44 = RHO * G_ACC * (L * B**3 / 12.0 + VOL * Z_B) - M_TOT * G_ACC * ZG
    c55 = RHO * G_ACC * (B * L**3 / 12.0 + VOL * Z_B) - M_TOT * G_ACC * ZG
    expected = np.zeros((8, 8))
    expected[2, 2] = c33
    expected[3, 3] = c44
    expected[4, 4] = c55
    expected[3, 7] = expected[7, 3] = expected[7, 7] = mpgl
    expected[4, 6] = expected[6, 4] = expected[6, 6] = mpgl
    np.testing.assert_allclose(C, expected, rtol=RTOL, atol=1e-6)
    assert C[2, 2] == pytest.approx(30_165_750.0)
    assert C[3, 3] == pytest.approx(1_538_453_250.0)
    assert C[4, 4] == pytest.approx(24_414_147_000.0)
    assert C[7, 7] == pytest.approx(98_100_000.0)


def test_static_condensation_puts_payload_at_crane_tip(matrices):
    _, C = matrices
    mpgl = M_P * G_ACC * WIRE
    # Condense the pendulum coordinates out (no load on them).
    ii = np.arange(6)
    jj = np.array([6, 7])
    C_cond = C[np.ix_(ii, ii)] - C[np.ix_(ii, jj)] @ np.linalg.solve(C[np.ix_(jj, jj)], C[np.ix_(jj, ii)])
    m_b = M_TOT - M_P
    z_gb = (M_TOT * ZG - M_P * ZP) / m_b
    # Hand value: payload weight applied at the crane tip.
    roll_tip = RHO * G_ACC * (L * B**3 / 12.0 + VOL * Z_B) - G_ACC * (m_b * z_gb + M_P * ZT)
    pitch_tip = RHO * G_ACC * (B * L**3 / 12.0 + VOL * Z_B) - G_ACC * (m_b * z_gb + M_P * ZT)
    assert C_cond[3, 3] == pytest.approx(C[3, 3] - mpgl, rel=RTOL)
    assert C_cond[3, 3] == pytest.approx(roll_tip, rel=RTOL)
    assert C_cond[4, 4] == pytest.approx(C[4, 4] - mpgl, rel=RTOL)
    assert C_cond[4, 4] == pytest.approx(pitch_tip, rel=RTOL)


def test_pendulum_on_fixed_barge_has_g_over_l(matrices):
    M, C = matrices
    for k in (6, 7):
        assert C[k, k] / M[k, k] == pytest.approx(G_ACC / WIRE, rel=RTOL)


def test_fixed_payload_equals_upper_left_block(matrices, case):
    M, C = matrices
    Mf, Cf = fixed_payload_matrices(case)
    np.testing.assert_allclose(Mf, M[:6, :6], rtol=RTOL, atol=1e-6)
    np.testing.assert_allclose(Cf, C[:6, :6], rtol=RTOL, atol=1e-6)
    np.testing.assert_allclose(
        np.diag(Mf), [M_TOT, M_TOT, M_TOT, M_TOT * KXX**2, M_TOT * KYY**2, M_TOT * KZZ**2], rtol=RTOL
    )


def test_non_equilibrium_raises(case):
    heavy = dataclasses.replace(case, total_mass=case.total_mass * 1.01)
    with pytest.raises(ValueError, match="equilibrium"):
        two_body_matrices(heavy)
    with pytest.raises(ValueError, match="equilibrium"):
        fixed_payload_matrices(heavy)
    off_centre = dataclasses.replace(case, centre_of_gravity=(0.5, 0.0, 1.0))
    with pytest.raises(ValueError, match="equilibrium"):
        two_body_matrices(off_centre)
    off_y = dataclasses.replace(case, centre_of_gravity=(0.0, -0.2, 1.0))
    with pytest.raises(ValueError, match="equilibrium"):
        fixed_payload_matrices(off_y)


def test_tolerance_keyword(case):
    slightly = dataclasses.replace(case, total_mass=case.total_mass * (1.0 + 1e-7))
    with pytest.raises(ValueError):
        two_body_matrices(slightly)
    M, C = two_body_matrices(slightly, rtol=1e-6)
    assert M.shape == (8, 8)


def test_invalid_payload_raises(case):
    with pytest.raises(ValueError):
        two_body_matrices(dataclasses.replace(case, payload_mass=case.total_mass))
    with pytest.raises(ValueError):
        two_body_matrices(dataclasses.replace(case, wire_length=-1.0))


def test_repeated_calls_are_fast(case, matrices):
    t0 = time.perf_counter()
    for _ in range(5):
        two_body_matrices(case)
        fixed_payload_matrices(case)
    assert (time.perf_counter() - t0) / 5 < 0.05
