"""
The state-space radiation model: cosine transform, rational fit, constraints, passivity, the barge.

Synthetic kernels are sums of second-order sections whose ``A(omega)``, ``B(omega)``
are computed here from the transfer function and whose ``K(t)`` comes from
:func:`scipy.signal.impulse`, independently of the module under test.  The motions
of the synthetic one-mode body and the RAOs of the barge are computed from the
coefficients by a direct solve (:func:`.frequency_domain.rao`), not by the fit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from floating_body_node.core.errors import FloatingBodyError
from floating_body_node.core.radiation import (
    RadiationFitError,
    RadiationStateSpace,
    check_passivity,
    fit_database,
    fit_radiation,
    kernel_time_grid,
    kramers_kronig_added_mass_inf,
    retardation_kernel,
)

BUNDLED_DB = Path(__file__).resolve().parent.parent / "config" / "crane_barge.npz"
OMEGA = np.arange(0.02, 3.0 + 1e-9, 0.02)          # the database grid [rad/s]
OMEGA_FIT_MAX = 2.4                                # the default top of the fitted data [rad/s]


class Sections:
    """``K(s) = sum_k (a_k s + b_k) / (s^2 + 2 zeta_k w_k s + w_k^2) [+ r / (s + sigma)]``, exp(+i omega t)."""

    def __init__(self, omega_n, zeta, a, b, real_pole=None):
        self.omega_n, self.zeta = np.asarray(omega_n, float), np.asarray(zeta, float)
        self.a, self.b = np.asarray(a, float), np.asarray(b, float)
        self.real_pole = real_pole                          # (r, sigma) or None

    def transfer(self, omega):
        s = 1j * np.asarray(omega, float)[:, None]
        k = ((self.a * s + self.b) / (s ** 2 + 2 * self.zeta * self.omega_n * s + self.omega_n ** 2)).sum(1)
        if self.real_pole is not None:
            r, sigma = self.real_pole
            k = k + r / (s[:, 0] + sigma)
        return k

    def poles(self):
        root = np.sqrt((self.zeta ** 2 - 1).astype(complex))
        p = [self.omega_n * (-self.zeta + root), self.omega_n * (-self.zeta - root)]
        if self.real_pole is not None:
            p.append([-self.real_pole[1]])
        return np.sort_complex(np.concatenate(p))

    def impulse(self, t):
        terms = [(np.array([a, b]), np.array([1.0, 2 * z * wn, wn ** 2]))
                 for wn, z, a, b in zip(self.omega_n, self.zeta, self.a, self.b)]
        if self.real_pole is not None:
            terms.append((np.array([self.real_pole[0]]), np.array([1.0, self.real_pole[1]])))
        num, den = np.zeros(1), np.ones(1)
        for n, d in terms:
            num = np.polyadd(np.polymul(num, d), np.polymul(n, den))
            den = np.polymul(den, d)
        return signal.impulse((num, den), T=t)[1]

    def coefficients(self, omega, added_mass_inf):
        k = self.transfer(omega)
        return added_mass_inf + k.imag / omega, k.real


def passive_kernel(scale=1e7):
    """Order 6, K(0) = 0 (sum b_k / w_k^2 = 0), Re K >= 0 at all omega (checked by the tests)."""
    wn = np.array([0.45, 0.9, 1.6])
    return Sections(wn, [0.35, 0.2, 0.4], scale * np.array([1.0, 0.6, 0.3]) * wn,
                    scale * np.array([0.3, -0.1, -0.2]) * wn ** 2)


def one_mode(kernel, added_mass_inf=5e6, omega=OMEGA):
    a, b = kernel.coefficients(omega, added_mass_inf)
    return omega, a[:, None, None], b[:, None, None], np.array([[added_mass_inf]])


DENSE = np.geomspace(1e-4, 100.0, 20000)


# ----------------------------------------------------------------------------- cosine transform


def test_cosine_transform_of_a_gaussian_pair():
    # (2/pi) int_0^inf w^2 exp(-w^2) cos(w t) dw = (1/2 - t^2/4) exp(-t^2/4) / sqrt(pi)
    omega = np.arange(0.02, 8.0 + 1e-9, 0.02)
    t = np.linspace(0.0, 30.0, 301)
    exact = (0.5 - t ** 2 / 4) * np.exp(-t ** 2 / 4) / np.sqrt(np.pi)
    kernel = retardation_kernel(omega, (omega ** 2 * np.exp(-omega ** 2))[:, None, None], t)
    assert kernel.shape == (t.size, 1, 1)
    assert np.max(np.abs(kernel[:, 0, 0] - exact)) < 2e-4 * exact.max()


def test_tail_removes_the_truncation_error():
    # (2/pi) int_0^inf cos(w t) / (1 + w^2) dw = exp(-t); data cut at 20 rad/s
    omega = np.arange(0.0, 20.0 + 1e-9, 0.02)
    t = np.linspace(0.0, 20.0, 201)
    damping = 1.0 / (1.0 + omega ** 2)
    cut = retardation_kernel(omega, damping, t, taper=False)
    tail = retardation_kernel(omega, damping, t, taper=False, tail=True)
    assert np.max(np.abs(cut - np.exp(-t))) > 2e-2          # the cut loses (2/pi) / 20 at t = 0
    assert np.max(np.abs(tail - np.exp(-t))) < 2e-4
    with pytest.raises(RadiationFitError, match="taper or the tail"):
        retardation_kernel(omega, damping, t, tail=True)


def test_cosine_transform_matches_the_impulse_response_of_a_rational_kernel():
    # also checks the convention K(i w) = B + i w (A - A_inf) <-> K(t) = (2/pi) int B cos
    kernel = passive_kernel()
    omega = np.arange(0.0, 100.0, 0.01)
    t = np.linspace(0.0, 60.0, 301)
    exact = kernel.impulse(t)
    numeric = retardation_kernel(omega, kernel.transfer(omega).real, t, taper=False, tail=True)
    assert np.max(np.abs(numeric - exact)) < 5e-4 * np.abs(exact).max()


# ----------------------------------------------------------------------------- fit of one coupling


def test_fit_recovers_a_known_rational_kernel():
    kernel = passive_kernel()
    assert kernel.transfer(DENSE).real.min() >= 0.0
    ss = fit_radiation(*one_mode(kernel), order=6)
    (fit,) = ss.couplings
    assert (fit.i, fit.j, fit.order, ss.n_states) == (0, 0, 6, 6)
    assert fit.r2_added_mass > 0.9999 and fit.r2_damping > 0.9999
    # only the data above omega_fit_max are left out (the screening finds nothing to remove)
    np.testing.assert_array_equal(fit.omega_excluded, OMEGA[OMEGA > OMEGA_FIT_MAX])
    # no pseudo-data beyond the data: an exactly rational kernel is recovered to round-off, also
    # above omega_fit_max where the fit extrapolates
    np.testing.assert_allclose(np.sort_complex(fit.poles), kernel.poles(), rtol=1e-9)
    k_true = kernel.transfer(OMEGA)
    k_fit = ss.transfer(OMEGA)[:, 0, 0]
    assert np.max(np.abs(k_fit - k_true)) < 1e-9 * np.abs(k_true).max()
    t = kernel_time_grid(OMEGA)
    h = kernel.impulse(t)
    assert np.max(np.abs(ss.kernel(t)[:, 0, 0] - h)) < 1e-8 * np.abs(h).max()
    a_fit, b_fit = ss.coefficients(OMEGA, np.array([[5e6]]))
    np.testing.assert_allclose(b_fit[:, 0, 0], k_fit.real)
    np.testing.assert_allclose(a_fit[:, 0, 0], 5e6 + k_fit.imag / OMEGA)
    assert abs(ss.transfer(np.array([0.0]))[0, 0, 0]) < 1e-12 * np.abs(k_true).max()
    assert np.all(np.linalg.eigvals(ss.a).real < 0)


def test_fit_is_independent_of_the_magnitude_of_the_kernel():
    # order 6, the kernel's: extra poles would be barely determined and stop anywhere within ~1e-5
    small = fit_radiation(*one_mode(passive_kernel(1.0), added_mass_inf=0.5), order=6)
    large = fit_radiation(*one_mode(passive_kernel(1e9), added_mass_inf=5e8), order=6)
    np.testing.assert_allclose(large.couplings[0].poles, small.couplings[0].poles, rtol=1e-6)
    np.testing.assert_allclose(large.transfer(OMEGA) / 1e9, small.transfer(OMEGA), rtol=0, atol=1e-8)
    # balanced realization: the gain is split between b and c
    assert 1e3 < np.abs(large.b).max() < 1e6 and 1e3 < np.abs(large.c).max() < 1e6


def test_pole_constraints_hold_for_a_lightly_damped_kernel():
    # a nearly undamped resonance in the band and a pole far above it: the fit must stay inside the box
    wn = np.array([0.6, 1.0, 6.0])
    kernel = Sections(wn, [0.3, 0.01, 0.2], 1e6 * np.array([1.0, 0.05, 0.5]) * wn,
                      1e6 * np.array([0.2, 0.0, -0.2]) * wn ** 2)
    ss = fit_radiation(*one_mode(kernel), order=8, zeta_min=0.08)
    (fit,) = ss.couplings
    assert fit.min_damping_ratio >= 0.08 - 1e-9
    assert np.all(fit.natural_frequencies >= OMEGA[0] * (1 - 1e-9))
    assert np.all(fit.natural_frequencies <= 1.2 * OMEGA[-1] * (1 + 1e-9))
    assert np.all(np.linalg.eigvals(ss.a).real < 0)
    assert check_passivity(ss, DENSE)[0]


def test_odd_order_uses_a_real_pole():
    # 2 sections and a real pole, with K(0) = b_1 / w_1^2 + b_2 / w_2^2 + r / sigma = 0
    wn = np.array([0.5, 1.1])
    kernel = Sections(wn, [0.3, 0.25], 1e7 * np.array([1.0, 0.5]) * wn, 1e7 * np.array([0.1, -0.3]) * wn ** 2,
                      real_pole=(0.2e7 * 1.8, 1.8))
    assert kernel.transfer(DENSE).real.min() >= 0.0
    ss = fit_radiation(*one_mode(kernel), order=5)
    (fit,) = ss.couplings
    assert fit.order == ss.n_states == 5
    assert np.sum(np.abs(fit.poles.imag) < 1e-12) == 1
    assert fit.r2_damping > 0.9999 and fit.r2_added_mass > 0.9999
    np.testing.assert_allclose(np.sort_complex(fit.poles), kernel.poles(), rtol=1e-9)
    assert abs(ss.transfer(np.array([0.0]))[0, 0, 0]) < 1e-12 * np.abs(kernel.transfer(OMEGA)).max()


def test_non_passive_data_are_repaired():
    # Re K < 0 around 1.4 rad/s; screening off, so the fit sees the negative damping
    wn = np.array([0.5, 1.5])
    kernel = Sections(wn, [0.3, 0.2], 1e7 * np.array([1.0, -0.4]) * wn, 1e7 * np.array([0.2, -0.2]) * wn ** 2)
    assert kernel.transfer(OMEGA).real.min() < -0.5 * kernel.transfer(OMEGA).real.max()
    ss = fit_radiation(*one_mode(kernel), order=4, screen_data=False)
    assert ss.couplings[0].passivity_repaired
    b_fit = ss.transfer(DENSE)[:, 0, 0].real
    assert b_fit.min() >= -1e-9 * b_fit.max()
    assert check_passivity(ss, np.linspace(0.0, 10.0, 5001))[0]


def test_matrix_passivity_of_a_coupled_pair_is_enforced():
    # each diagonal is passive, but B_12 = 1.2 B_11 = 1.2 B_22 makes the 2 x 2 matrix indefinite
    kernel = passive_kernel()
    a, b = kernel.coefficients(OMEGA, 5e6)
    added_mass = np.stack([a, 1.2 * a, 1.2 * a, a], axis=1).reshape(-1, 2, 2)
    damping = np.stack([b, 1.2 * b, 1.2 * b, b], axis=1).reshape(-1, 2, 2)
    a_inf = np.array([[5e6, 6e6], [6e6, 5e6]])
    with pytest.raises(RadiationFitError, match="screening"):       # every frequency is impossible
        fit_radiation(OMEGA, added_mass, damping, a_inf, order=6)
    ss = fit_radiation(OMEGA, added_mass, damping, a_inf, order=6, screen_data=False)
    is_passive, min_eig, _ = check_passivity(ss, np.linspace(0.0, 10.0, 4001))
    assert is_passive
    k = ss.transfer(np.array([1.0]))[0].real
    assert abs(k[0, 1]) <= np.sqrt(k[0, 0] * k[1, 1]) * (1 + 1e-9)


def antisymmetric_part():
    """
    Two of the sections of :func:`passive_kernel`, combined so that ``K(0) = lim s K(s) = K'(0) = 0``.

    In ``(a_k s + b_k) / (s^2 + 2 zeta_k w_k s + w_k^2)`` these are ``sum b_k / w_k^2``,
    ``sum a_k`` and ``sum (a_k / w_k^2 - 2 zeta_k b_k / w_k^3)``: three equations for four numbers.
    """
    wn, zeta = np.array([0.45, 0.9]), np.array([0.35, 0.2])
    rows = np.array([[0.0, 0.0, 1 / wn[0] ** 2, 1 / wn[1] ** 2], [1.0, 1.0, 0.0, 0.0],
                     [1 / wn[0] ** 2, 1 / wn[1] ** 2, -2 * zeta[0] / wn[0] ** 3, -2 * zeta[1] / wn[1] ** 3]])
    a1, a2, b1, b2 = np.linalg.svd(rows)[2][-1]
    return Sections(wn, zeta, [a1, a2], [b1, b2])


def test_asymmetric_pair_is_fitted_to_its_own_data():
    # K_01 = K_s / 2 + K_a, K_10 = K_s / 2 - K_a, with asymmetric A_inf: each ordered coupling keeps
    # its own data; Herm K = [[Re K_s, Re K_s / 2 + i Im K_a], [..., Re K_s]] stays PSD for a small K_a
    sym, anti = passive_kernel(), antisymmetric_part()
    re_s, im_a = sym.transfer(DENSE).real, anti.transfer(DENSE).imag
    eps = 0.5 * np.min(np.sqrt(0.75) * re_s / np.maximum(np.abs(im_a), 1e-300))
    transfer = {(0, 0): sym.transfer, (1, 1): sym.transfer,
                (0, 1): lambda w: 0.5 * sym.transfer(w) + eps * anti.transfer(w),
                (1, 0): lambda w: 0.5 * sym.transfer(w) - eps * anti.transfer(w)}
    a_inf = np.array([[5e6, 2e6], [3e6, 5e6]])
    added_mass = np.zeros((OMEGA.size, 2, 2))
    damping = np.zeros((OMEGA.size, 2, 2))
    for (i, j), tf in transfer.items():
        k = tf(OMEGA)
        added_mass[:, i, j], damping[:, i, j] = a_inf[i, j] + k.imag / OMEGA, k.real
    asymmetry = (transfer[(0, 1)](OMEGA) - transfer[(1, 0)](OMEGA))
    assert np.abs(asymmetry).max() > 0.05 * np.abs(sym.transfer(OMEGA)).max()
    ss = fit_radiation(OMEGA, added_mass, damping, a_inf, order=6)
    k = ss.transfer(OMEGA)
    for (i, j), tf in transfer.items():
        assert np.max(np.abs(k[:, i, j] - tf(OMEGA))) < 1e-9 * np.abs(tf(OMEGA)).max(), (i, j)
    np.testing.assert_allclose(ss.couplings[1].poles, ss.couplings[2].poles)      # (0, 1), (1, 0) share them
    assert check_passivity(ss, DENSE)[0]
    a_fit, _ = ss.coefficients(OMEGA, a_inf)
    np.testing.assert_allclose(a_fit, added_mass, rtol=1e-9)


def one_mode_motion(omega, added_mass, damping, mass, stiffness):
    """Motion per unit force of one mode, ``1 / (-w^2 (M + A) - i w B + C)``."""
    return 1.0 / (-omega ** 2 * (mass + added_mass) - 1j * omega * damping + stiffness)


def test_response_weighting_reproduces_the_motions():
    # A_inf 1 % (of the spread of A) above the Kramers-Kronig value: no passive kernel matches A(omega);
    # with mass and stiffness the fit puts the misfit where the motion (resonance 0.74 rad/s) does not feel it
    kernel = passive_kernel()
    omega, a, b, a_inf = one_mode(kernel)
    a_inf_db = a_inf + 0.01 * np.abs(a[:, 0, 0] - a_inf[0, 0]).max()
    mass, stiffness = np.array([[2e7]]), np.array([[0.64 * 3.3e7]])
    exact = one_mode_motion(omega, a[:, 0, 0], b[:, 0, 0], mass[0, 0], stiffness[0, 0])
    shown = np.abs(exact) > 0.1 * np.abs(exact).max()
    errors = []
    for weighting in ({}, dict(mass=mass, stiffness=stiffness)):
        ss = fit_radiation(omega, a, b, a_inf_db, **weighting)
        assert check_passivity(ss, DENSE)[0]
        a_fit, b_fit = ss.coefficients(omega, a_inf_db)
        motion = one_mode_motion(omega, a_fit[:, 0, 0], b_fit[:, 0, 0], mass[0, 0], stiffness[0, 0])
        errors.append(np.max(np.abs(motion / exact - 1.0)[shown]))
    assert errors[1] < 0.6 * errors[0] and errors[1] < 0.006, errors


def test_kramers_kronig_added_mass_inf_of_a_known_kernel():
    # the exact kernel's A_inf from its A(omega), B(omega) alone, to a small fraction of the spread of A;
    # the estimates agree over the band (a consistent database)
    kernel = passive_kernel()
    for omega, tol in ((OMEGA, 1e-3), (np.arange(0.02, 10.0, 0.02), 1e-5)):
        a, b = kernel.coefficients(omega, 5e6)
        a_inf, spread = kramers_kronig_added_mass_inf(omega, a, b, (0.02, 2.4))
        assert abs(a_inf - 5e6) < tol * np.ptp(a), (omega[-1], a_inf)
        assert spread < 1e-3 * np.ptp(a)


def test_consistent_added_mass_inf_repairs_a_wrong_one():
    # A_inf 1 % (of the spread of A) off: made consistent, it comes back to the exact kernel's and the
    # motions follow the data to 0.01 %; the system carries the A_inf it goes with
    kernel = passive_kernel()
    omega = np.arange(0.02, 6.0, 0.02)
    _, a, b, a_inf = one_mode(kernel, omega=omega)
    a_inf_db = a_inf + 0.01 * np.ptp(a)
    mass, stiffness = np.array([[2e7]]), np.array([[0.64 * 3.3e7]])
    ss = fit_radiation(omega, a, b, a_inf_db, mass=mass, stiffness=stiffness, order=6, omega_fit_max=None,
                       consistent_added_mass_inf=True)
    assert abs(ss.added_mass_inf[0, 0] - a_inf[0, 0]) < 1e-4 * np.ptp(a)
    assert check_passivity(ss, DENSE)[0]
    a_fit, b_fit = ss.coefficients(omega)
    exact = one_mode_motion(omega, a[:, 0, 0], b[:, 0, 0], mass[0, 0], stiffness[0, 0])
    motion = one_mode_motion(omega, a_fit[:, 0, 0], b_fit[:, 0, 0], mass[0, 0], stiffness[0, 0])
    assert np.max(np.abs(motion / exact - 1.0)) < 1e-4
    fixed = fit_radiation(omega, a, b, a_inf_db, mass=mass, stiffness=stiffness, order=6, omega_fit_max=None)
    np.testing.assert_array_equal(fixed.added_mass_inf, a_inf_db)


def test_threshold_and_dry_modes_select_the_couplings():
    kernel = passive_kernel()
    a, b = kernel.coefficients(OMEGA, 5e6)
    n = 4                                   # 0-1 coupled, 2 with a round-off coupling to 0, 3 dry
    added_mass = np.zeros((OMEGA.size, n, n))
    damping = np.zeros((OMEGA.size, n, n))
    for (i, j), factor in {(0, 0): 1.0, (1, 1): 1.0, (2, 2): 2.0, (0, 1): 0.3, (1, 0): 0.3,
                           (0, 2): 1e-9, (2, 0): 1e-9}.items():
        added_mass[:, i, j] = factor * a
        damping[:, i, j] = factor * b
    a_inf = added_mass[-1] * 0 + np.diag([5e6, 5e6, 1e7, 0.0])
    a_inf[0, 1] = a_inf[1, 0] = 1.5e6
    a_inf[0, 2] = a_inf[2, 0] = 5e-3
    wetted = np.array([True, True, True, False])
    ss = fit_radiation(OMEGA, added_mass, damping, a_inf, wetted, order=4)
    assert [(f.i, f.j) for f in ss.couplings] == [(0, 0), (0, 1), (1, 0), (1, 1), (2, 2)]
    assert ss.n_states == 5 * 4
    assert ss.b.shape == (20, 4) and ss.c.shape == (4, 20)
    assert not ss.b[:, 3].any() and not ss.c[3].any()
    k = ss.transfer(OMEGA)
    assert not k[:, 0, 2].any() and not k[:, 2, 0].any()
    np.testing.assert_allclose(k[:, 0, 1], k[:, 1, 0])        # symmetric data, symmetric fit
    # every block feeds from one velocity and writes to one row
    for start in range(0, ss.n_states, 4):
        rows = slice(start, start + 4)
        assert np.count_nonzero(np.any(ss.b[rows] != 0, axis=0)) == 1
        assert np.count_nonzero(np.any(ss.c[:, rows] != 0, axis=1)) == 1
    loose = fit_radiation(OMEGA, added_mass, damping, a_inf, wetted, order=4, threshold=1e-12)
    assert (0, 2) in [(f.i, f.j) for f in loose.couplings]


# ----------------------------------------------------------------------------- check_passivity and errors


def test_check_passivity_on_first_order_systems():
    omega = np.linspace(0.0, 10.0, 1001)
    negative = RadiationStateSpace(a=np.array([[-1.0]]), b=np.array([[1.0]]), c=np.array([[-1.0]]), couplings=())
    is_passive, min_eig, at = check_passivity(negative, omega)       # K = -1 / (s + 1)
    assert not is_passive and min_eig == pytest.approx(-1.0) and at == 0.0
    positive = RadiationStateSpace(a=np.array([[-1.0]]), b=np.array([[1.0]]), c=np.array([[1.0]]), couplings=())
    is_passive, min_eig, at = check_passivity(positive, omega)       # Re K = 1 / (1 + w^2)
    assert is_passive and min_eig == pytest.approx(1.0 / 101.0) and at == 10.0


@pytest.mark.parametrize("change, message", [
    (dict(order=1), "order"),
    (dict(zeta_min=0.0), "zeta_min"),
    (dict(omega=OMEGA[::-1]), "increasing"),
    (dict(damping=np.zeros((OMEGA.size, 2, 2))), "shape"),
    (dict(wetted_dof=np.array([True, False])), "wetted_dof"),
    (dict(pole_band=(2.0, 1.0)), "pole_band"),
    (dict(mass=np.eye(1)), "both mass and stiffness"),
    (dict(mass=np.eye(2), stiffness=np.eye(2)), "mass and stiffness must be"),
    (dict(motion_band=(1.0, 0.5)), "motion_band"),
])
def test_bad_input_raises_a_specific_error(change, message):
    omega, a, b, a_inf = one_mode(passive_kernel())
    kwargs = dict(omega=omega, added_mass=a, damping=b, added_mass_inf=a_inf)
    kwargs.update(change)
    with pytest.raises(RadiationFitError, match=message) as info:
        fit_radiation(**kwargs)
    assert isinstance(info.value, FloatingBodyError)


# ----------------------------------------------------------------------------- the crane barge

#: The RAO acceptance: frequencies, headings and tunings (extra damping per mode, as the node's
#: ``extra_damping`` parameter) where the fit's A, B must reproduce the database's RAOs, ...
RAO_BAND = (0.3, 1.4)
RAO_HEADINGS_DEG = (90.0, 135.0)
RAO_TUNINGS = (None, {"roll": 1.0e8, "pendulum_alpha": 2.0e6, "pendulum_gamma": 2.0e6})
#: ... wherever a mode moves more than this fraction of its maximum over the band, ...
RAO_SHOWN = 0.1
#: ... to within these, modes and the wire tension (the payload's vertical acceleration, the most
#: sensitive output).  The database's A_inf is 0.8 % (heave) and 0.5 % (pitch) above the value that
#: A(omega), B(omega) imply (Kramers-Kronig), which no passive kernel can reproduce; fit_database
#: fits A_inf with the kernel (docstring of core.radiation.kramers_kronig), which brings heave from 0.55 % to
#: 0.05 % and the tension from 1.6 % to 0.65 %; the largest error left is sway's, 0.9 % at 90 deg.
RAO_AMPLITUDE_TOL = 0.010
RAO_PHASE_TOL_DEG = 0.6


def with_tension(db, omega, x):
    """Return the mode RAOs (n_omega, N) and the wire tension's, from the frequency-domain load map."""
    from floating_body_node.core.model import load_raos
    names, loads = load_raos(db, x, omega)
    return np.column_stack([x, loads[:, names.index("wire_tension")]])


@pytest.fixture(scope="module")
def barge_fit():
    if not BUNDLED_DB.is_file():
        pytest.skip(f"{BUNDLED_DB} not found: run the precompute")
    from floating_body_node.core.database import load_database
    db = load_database(BUNDLED_DB)
    return db, fit_database(db)


def test_crane_barge_radiation_model(barge_fit):
    db, ss = barge_fit
    kept = {(f.i + 1, f.j + 1) for f in ss.couplings}
    assert kept == {(1, 1), (2, 2), (3, 3), (4, 4), (5, 5), (6, 6), (1, 5), (5, 1), (2, 4), (4, 2)}
    assert ss.n_states == sum(f.order for f in ss.couplings) == 80
    assert np.all(np.linalg.eigvals(ss.a).real < 0)
    # passive up to round-off relative to the largest |K| (pitch, ~7e9), on a grid that no part of
    # the fit used
    dense = np.linspace(0.0, 10.0, 4001)
    _, min_eig, at = check_passivity(ss, dense)
    assert min_eig > -1e-9 * np.abs(ss.transfer(dense)).max(), f"min eigenvalue {min_eig} at {at} rad/s"
    for f in ss.couplings:
        assert f.min_damping_ratio >= 0.05 - 1e-9
        assert np.all(f.natural_frequencies <= 1.2 * db.omega[-1] * (1 + 1e-9))
        # only the top of the band is not fitted (above omega_fit_max, where the mesh is marginal)
        assert np.all(f.omega_excluded > 2.2) and f.omega_excluded.size <= db.omega.size // 4
        if f.i == f.j:
            # B and the kernel follow the data; A does not everywhere (its A_inf is inconsistent), the
            # RAO test checks it where it matters
            # roll: with its Kramers-Kronig A_inf (-0.13 %) the fit gives up some damping above the
            # fitted band (2.4 - 3 rad/s), 0.96 / 0.956 where the database's A_inf gave > 0.97 / 0.98
            low = 0.95 if db.dof_names[f.i] == "roll" else 0.97
            assert f.r2_damping > low, f
            assert f.r2_kernel_tail > low + 0.005 if low < 0.97 else f.r2_kernel_tail > 0.98, f
    k_fit = ss.transfer(np.concatenate([[0.0], db.omega]))
    assert np.abs(k_fit[0]).max() < 1e-12 * np.abs(k_fit).max()
    assert not k_fit[:, 6:].any() and not k_fit[:, :, 6:].any()     # the dry pendulum modes


def test_crane_barge_raos_of_the_fit(barge_fit):
    from floating_body_node.core.frequency_domain import rao
    db, ss = barge_fit
    fitted = db.subset(db.dof_names)
    fitted.added_mass, fitted.radiation_damping = ss.coefficients(db.omega)
    omega = db.omega[(db.omega >= RAO_BAND[0] - 1e-9) & (db.omega <= RAO_BAND[1] + 1e-9)]
    names = tuple(db.dof_names) + ("wire_tension",)
    amplitude_error = np.zeros(len(names))
    phase_error = np.zeros(len(names))
    for tuning in RAO_TUNINGS:
        for heading in RAO_HEADINGS_DEG:
            reference = with_tension(db, omega, rao(db, omega, heading, tuning))
            fit = with_tension(db, omega, rao(fitted, omega, heading, tuning))
            shown = np.abs(reference) > RAO_SHOWN * np.abs(reference).max(axis=0)
            amplitude = np.abs(np.abs(fit) / np.abs(reference) - 1.0)
            phase = np.abs(np.degrees(np.angle(fit / reference)))
            amplitude_error = np.maximum(amplitude_error, np.where(shown, amplitude, 0.0).max(axis=0))
            phase_error = np.maximum(phase_error, np.where(shown, phase, 0.0).max(axis=0))
    report = ", ".join(f"{name} {100 * a:.2f} % {p:.2f} deg"
                       for name, a, p in zip(names, amplitude_error, phase_error))
    assert amplitude_error.max() < RAO_AMPLITUDE_TOL, report
    assert phase_error.max() < RAO_PHASE_TOL_DEG, report
