"""
The rational model of one coupling: its basis in the residues, derivatives, asymptotes, realization.

A coupling's kernel is a sum of second-order sections plus one real pole if
its order is odd (package docstring, "Method"),

``K(s) = sum_k omega_k (alpha_k s + beta_k omega_k) / (s^2 + 2 zeta_k omega_k s + omega_k^2)
[+ rho sigma / (s + sigma)]``,

linear in the scaled residues ``coef = (alpha_1, beta_1, ..., [rho])`` for fixed
poles: :func:`rational_basis` gives ``K(i omega) = basis @ coef`` (time
dependence ``exp(+i omega t)``, ``omega`` [rad/s]), and the other functions the
rows of the constraints (the moments at ``s = 0`` and ``s -> inf``, the
asymptotes of ``Re K``) and their derivatives with respect to the pole
parameters ``theta = (log omega_k, zeta_k, log sigma)``.

Realization
-----------
Each section is the real block ``[[0, omega_k], [-omega_k, -2 zeta_k omega_k]]``
with input ``[0, g]`` and output ``[b / omega_k, a] / g``, ``g = sqrt(|(b /
omega_k, a)|)``: its eigenvalues are the section's poles, its state matrix
entries are of the order of ``omega_k`` and its gain is split evenly between
input and output whatever the magnitude of ``K`` (``K_44 ~ 1e9``, ``K_33 ~ 1e7``
for the crane barge).  The blocks are stacked block-diagonally; ``Br`` feeds
``q'_j`` into the blocks of coupling ``(i, j)`` and ``Cr`` writes them into row
``i``, so the number of states is the sum of the orders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Rational", "rational_basis", "rational_basis_derivative", "asymptote_rows", "asymptote_derivative",
           "moment_rows", "moment_derivative"]


@dataclass
class Rational:
    """
    A rational kernel ``K(s)`` in poles and scaled residues.

    ``K(s) = sum_k omega_k (alpha_k s + beta_k omega_k) / (s^2 + 2 zeta_k omega_k s + omega_k^2)
    [+ rho sigma / (s + sigma)]``: the scaled residues ``coef = (alpha_1, beta_1, ..., [rho])``
    are O(K) at the poles whatever the poles, which keeps the least squares well scaled.
    """

    omega_n: np.ndarray   # (m,) natural frequencies of the second-order sections [rad/s]
    zeta: np.ndarray      # (m,) their damping ratios
    sigma: np.ndarray     # (0,) or (1,) the real pole's -p [rad/s]
    coef: np.ndarray      # (2 m [+ 1],) scaled residues

    @property
    def order(self) -> int:
        return 2 * self.omega_n.size + self.sigma.size

    def basis(self, omega: np.ndarray) -> np.ndarray:
        """(n_omega, n_coef) complex: ``K(i omega) = basis @ coef``."""
        return rational_basis(np.asarray(omega, dtype=float), self.omega_n, self.zeta, self.sigma)

    def response(self, omega: np.ndarray) -> np.ndarray:
        return self.basis(omega) @ self.coef

    def asymptote_rows(self) -> np.ndarray:
        """(2, n_coef), see :func:`asymptote_rows`."""
        return asymptote_rows(self.omega_n, self.zeta, self.sigma)

    def kernel(self, t: np.ndarray) -> np.ndarray:
        """Impulse response ``K(t)`` (n_t,), exact."""
        t = np.asarray(t, dtype=float)[:, None]
        wn, z = self.omega_n, self.zeta
        a = self.coef[0:2 * wn.size:2] * wn
        b = self.coef[1:2 * wn.size:2] * wn ** 2
        decay = z * wn
        wd = wn * np.sqrt(np.clip(1.0 - z ** 2, 0.0, None))
        # e^{-decay t} [a cos(wd t) + (b - a decay) sin(wd t) / wd]; sin(wd t)/wd -> t at zeta = 1
        k = np.exp(-decay * t) * (a * np.cos(wd * t) + (b - a * decay) * t * np.sinc(wd * t / np.pi))
        out = k.sum(axis=1)
        if self.sigma.size:
            out = out + self.coef[-1] * self.sigma[0] * np.exp(-self.sigma[0] * t[:, 0])
        return out

    def poles(self) -> np.ndarray:
        wn, z = self.omega_n, self.zeta
        root = np.sqrt((z ** 2 - 1.0).astype(complex))
        p = np.concatenate([wn * (-z + root), wn * (-z - root), -self.sigma])
        return p[np.lexsort((p.imag, np.abs(p)))]

    def realization(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Real block-diagonal ``(a, b, c)`` of this coupling: (n, n), (n,), (n,)."""
        n = self.order
        a = np.zeros((n, n))
        b = np.zeros(n)
        c = np.zeros(n)
        for k, (wn, z) in enumerate(zip(self.omega_n, self.zeta)):
            s = slice(2 * k, 2 * k + 2)
            a[s, s] = [[0.0, wn], [-wn, -2.0 * z * wn]]
            # section (A s + B)/(s^2 + 2 z wn s + wn^2) with A = alpha wn, B = beta wn^2:
            # output [B / wn, A] against input [0, 1]; split the gain evenly between b and c.
            out = np.array([self.coef[2 * k + 1] * wn, self.coef[2 * k] * wn])
            gain = math.sqrt(float(np.linalg.norm(out))) or 1.0
            b[2 * k + 1] = gain
            c[s] = out / gain
        if self.sigma.size:
            r = self.coef[-1] * self.sigma[0]
            gain = math.sqrt(abs(r)) or 1.0
            a[-1, -1] = -self.sigma[0]
            b[-1] = gain
            c[-1] = r / gain
        return a, b, c


def rational_basis(omega: np.ndarray, omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """(n_omega, n_coef) complex: ``K(i omega) = basis @ coef`` for the poles ``omega_n``, ``zeta``, ``sigma``."""
    s = 1j * omega[:, None]
    den = s ** 2 + 2.0 * zeta * omega_n * s + omega_n ** 2
    m = omega_n.size
    out = np.empty((omega.size, 2 * m + sigma.size), dtype=complex)
    out[:, 0:2 * m:2] = omega_n * s / den
    out[:, 1:2 * m:2] = omega_n ** 2 / den
    if sigma.size:
        out[:, -1] = sigma[0] / (s[:, 0] + sigma[0])
    return out


def rational_basis_derivative(omega: np.ndarray, omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray,
                              coef: np.ndarray) -> np.ndarray:
    """
    (n_omega, n_theta) complex: derivatives of ``basis @ coef`` with respect to the pole parameters.

    The pole parameters are ``theta = (log omega_k, zeta_k, log sigma)``; the residues are fixed.
    """
    m = omega_n.size
    s = 1j * omega[:, None]
    den = s ** 2 + 2.0 * zeta * omega_n * s + omega_n ** 2
    ca, cb = coef[0:2 * m:2], coef[1:2 * m:2]
    num = ca * omega_n * s + cb * omega_n ** 2
    d_den_dw = 2.0 * zeta * s + 2.0 * omega_n
    cols = [omega_n * ((ca * s + 2.0 * cb * omega_n) / den - num * d_den_dw / den ** 2),
            -num * 2.0 * omega_n * s / den ** 2]
    if sigma.size:
        sg = sigma[0]
        cols.append((coef[-1] * sg * s[:, 0] / (s[:, 0] + sg) ** 2)[:, None])
    return np.concatenate(cols, axis=1)


def asymptote_rows(omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """
    Rows (2, n_coef) of the low- and high-frequency asymptotes of ``Re K(i omega)``.

    ``Re K(i omega) ~ (row_0 @ coef) omega^2`` as omega -> 0 (given ``K(0) = 0``)
    and ``~ (row_1 @ coef) / omega^2`` as omega -> inf.
    """
    m = omega_n.size
    out = np.zeros((2, 2 * m + sigma.size))
    out[0, 0:2 * m:2] = 2.0 * zeta / omega_n ** 2
    out[0, 1:2 * m:2] = (1.0 - 4.0 * zeta ** 2) / omega_n ** 2
    out[1, 0:2 * m:2] = 2.0 * zeta * omega_n ** 2
    out[1, 1:2 * m:2] = -omega_n ** 2
    if sigma.size:
        out[:, -1] = [-1.0 / sigma[0] ** 2, sigma[0] ** 2]
    return out


def asymptote_derivative(omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray,
                         coef: np.ndarray) -> np.ndarray:
    """(2, n_theta): derivatives of ``asymptote_rows(...) @ coef`` with respect to ``theta``."""
    m = omega_n.size
    alpha, beta = coef[0:2 * m:2], coef[1:2 * m:2]
    out = np.zeros((2, 2 * m + sigma.size))
    out[0, :m] = -2.0 * (2.0 * zeta * alpha + (1.0 - 4.0 * zeta ** 2) * beta) / omega_n ** 2
    out[0, m:2 * m] = (2.0 * alpha - 8.0 * zeta * beta) / omega_n ** 2
    out[1, :m] = 2.0 * (2.0 * zeta * alpha - beta) * omega_n ** 2
    out[1, m:2 * m] = 2.0 * alpha * omega_n ** 2
    if sigma.size:
        out[:, -1] = [2.0 * coef[-1] / sigma[0] ** 2, 2.0 * coef[-1] * sigma[0] ** 2]
    return out


def moment_rows(omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """
    Rows (3, n_coef) giving, from the scaled residues, ``K(0)``, ``lim s K(s)`` and ``K'(0)``.

    A section ``omega_k (alpha_k s + beta_k omega_k) / (s^2 + 2 zeta_k omega_k s + omega_k^2)``
    contributes ``beta_k``, ``omega_k alpha_k`` and ``(alpha_k - 2 zeta_k beta_k) / omega_k``; the
    real pole ``rho sigma / (s + sigma)`` contributes ``rho``, ``rho sigma`` and ``-rho / sigma``.
    """
    m = omega_n.size
    rows = np.zeros((3, 2 * m + sigma.size))
    rows[0, 1:2 * m:2] = 1.0
    rows[1, 0:2 * m:2] = omega_n
    rows[2, 0:2 * m:2] = 1.0 / omega_n
    rows[2, 1:2 * m:2] = -2.0 * zeta / omega_n
    if sigma.size:
        rows[:, -1] = [1.0, sigma[0], -1.0 / sigma[0]]
    return rows


def moment_derivative(omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """(3, n_theta): derivatives of ``moment_rows(...) @ coef`` with respect to ``theta``."""
    m = omega_n.size
    alpha, beta = coef[0:2 * m:2], coef[1:2 * m:2]
    out = np.zeros((3, 2 * m + sigma.size))
    out[1, :m] = omega_n * alpha
    out[2, :m] = -(alpha - 2.0 * zeta * beta) / omega_n
    out[2, m:2 * m] = -2.0 * beta / omega_n
    if sigma.size:
        out[1, -1] = coef[-1] * sigma[0]
        out[2, -1] = coef[-1] / sigma[0]
    return out
