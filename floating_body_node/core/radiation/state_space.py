"""
The fitted radiation system and its per-coupling report.

:class:`RadiationStateSpace` is the linear system ``x_r' = a x_r + b q'``, ``mu =
c x_r`` that replaces the radiation memory (the package docstring gives the
equation, the time dependence ``exp(+i omega t)`` and the index order ``[omega,
i, j]``); ``a`` is block diagonal, one block per second-order section (and per
real pole), the blocks of coupling ``(i, j)`` fed by ``q'_j`` and written into
row ``i`` (:meth:`.basis.Rational.realization`).  :class:`CouplingFit` reports
each coupling's order, poles and fit quality.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from ..errors import RadiationFitError

__all__ = ["CouplingFit", "RadiationStateSpace", "connected_components"]


@dataclass(frozen=True)
class CouplingFit:
    """
    Fit of one coupling ``K_ij(s)`` and its quality.

    Attributes
    ----------
    i, j : int
        Influenced and radiating mode (0-based, order of :mod:`.conventions`).
    order : int
        Number of poles (states of the coupling's block).
    r2_kernel : float
        R^2 of ``K_fit(t)`` against :func:`retardation_kernel` (tapered) of the
        screened data ``B_ij``, on :func:`kernel_time_grid`.
    r2_added_mass, r2_damping : float
        R^2 of ``A_fit = A_inf + Im K_fit(i omega) / omega`` and of ``B_fit = Re
        K_fit(i omega)`` against the data ``A_ij``, ``B_ij`` at the frequencies
        that pass the data screening (also those above ``omega_fit_max``).
    poles : np.ndarray
        The ``order`` complex poles [rad/s], by increasing modulus.
    passivity_repaired : bool
        True if the passivity constraints moved the residues away from the
        unconstrained least-squares optimum for the final poles.
    omega_excluded : np.ndarray
        Frequencies [rad/s] not fitted: above ``omega_fit_max`` or left out by
        the data screening.
    r2_added_mass_all, r2_damping_all : float
        The same R^2 at all the frequencies of the data.
    r2_kernel_tail : float
        R^2 of ``K_fit(t)`` against the transform of the screened data continued
        by the ``1 / omega^2`` tail (``retardation_kernel(..., taper=False, tail=True)``).

    """

    i: int
    j: int
    order: int
    r2_kernel: float
    r2_added_mass: float
    r2_damping: float
    poles: np.ndarray
    passivity_repaired: bool = False
    omega_excluded: np.ndarray = field(default_factory=lambda: np.zeros(0))
    r2_added_mass_all: float = math.nan
    r2_damping_all: float = math.nan
    r2_kernel_tail: float = math.nan

    @property
    def min_damping_ratio(self) -> float:
        """Smallest damping ratio ``-Re(p) / |p|`` of the poles."""
        return float(np.min(-self.poles.real / np.abs(self.poles)))

    @property
    def natural_frequencies(self) -> np.ndarray:
        """``|p|`` of the poles [rad/s]."""
        return np.abs(self.poles)


@dataclass(frozen=True)
class RadiationStateSpace:
    """
    The radiation system ``x_r' = a x_r + b q'``, ``mu = c x_r`` (no direct term).

    Attributes
    ----------
    a : np.ndarray
        (n_r, n_r) state matrix [1/s], block diagonal, one block per section.
    b : np.ndarray
        (n_r, N) input matrix (from the velocities ``q'``).
    c : np.ndarray
        (N, n_r) output matrix (to the memory forces ``mu``).
    couplings : tuple of CouplingFit
        The kept couplings, sorted by ``(i, j)``; their states follow in ``a`` in
        that order.
    added_mass_inf : np.ndarray or None
        (N, N) the ``A_inf`` that goes with this kernel in the Cummins equation
        (the data's, or its Kramers-Kronig value, ``fit_radiation(...,
        consistent_added_mass_inf=True)``); None if unknown (a hand-built system).

    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    couplings: tuple[CouplingFit, ...]
    added_mass_inf: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        """Number of radiation states ``n_r`` (the sum of the coupling orders)."""
        return int(self.a.shape[0])

    @property
    def n_dof(self) -> int:
        """Number of modes N."""
        return int(self.c.shape[0])

    def transfer(self, omega: np.ndarray) -> np.ndarray:
        """
        Transfer matrix ``K_fit(i omega) = c (i omega I - a)^-1 b``.

        Parameters
        ----------
        omega : np.ndarray
            (n_omega,) frequencies [rad/s]; 0 is allowed.

        Returns
        -------
        np.ndarray
            (n_omega, N, N) complex, ``[omega, i, j]``, time dependence
            ``exp(+i omega t)`` (package docstring).

        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        out = np.zeros((omega.size, self.n_dof, self.n_dof), dtype=complex)
        for idx in _diagonal_blocks(self.a):
            ab, bb, cb = self.a[np.ix_(idx, idx)], self.b[idx], self.c[:, idx]
            eye = np.eye(idx.size)
            for chunk in np.array_split(np.arange(omega.size), max(1, omega.size * idx.size ** 2 // 2_000_000)):
                lhs = 1j * omega[chunk, None, None] * eye - ab
                x = np.linalg.solve(lhs, np.broadcast_to(bb, (chunk.size,) + bb.shape))
                out[chunk] += cb @ x
        return out

    def kernel(self, t: np.ndarray) -> np.ndarray:
        """Impulse response ``K_fit(t) = c expm(a t) b`` (n_t, N, N) [t, i, j], for ``t >= 0`` [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if np.any(t < 0):
            raise RadiationFitError("kernel: times must be >= 0 (the kernel is causal)")
        out = np.zeros((t.size, self.n_dof, self.n_dof))
        for idx in _diagonal_blocks(self.a):
            ab, bb, cb = self.a[np.ix_(idx, idx)], self.b[idx], self.c[:, idx]
            phi = linalg.expm(t[:, None, None] * ab)
            out += cb @ phi @ bb
        return out

    def coefficients(self, omega: np.ndarray, added_mass_inf: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the added mass and damping reconstructed from the fit, ``(A_fit, B_fit)``, each (n_omega, N, N).

        ``A_fit = A_inf + Im K_fit(i omega) / omega`` and ``B_fit = Re K_fit(i omega)``
        (``omega > 0``); ``A_inf`` is the system's own :attr:`added_mass_inf`
        unless given.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if np.any(omega <= 0):
            raise RadiationFitError("coefficients: the added mass needs omega > 0")
        if added_mass_inf is None:
            if self.added_mass_inf is None:
                raise RadiationFitError("coefficients: this system carries no A_inf; pass added_mass_inf")
            added_mass_inf = self.added_mass_inf
        k = self.transfer(omega)
        return np.asarray(added_mass_inf)[None] + k.imag / omega[:, None, None], k.real

    def summary(self) -> str:
        """
        Return a plain-text table of the couplings: order, fit quality, smallest pole damping, screening.

        Modes are numbered from 1 here, as in the usual ``K_11 ... K_66`` notation.
        """
        lines = [" i  j  order  R2 K(t)   R2 K tail  R2 A      R2 B      zeta_min  excluded  repaired"]
        for f in self.couplings:
            lines.append(f"{f.i + 1:2d} {f.j + 1:2d}  {f.order:5d}  {f.r2_kernel:.6f}  {f.r2_kernel_tail:.6f}   "
                         f"{f.r2_added_mass:.6f}  {f.r2_damping:.6f}  {f.min_damping_ratio:.4f}    "
                         f"{f.omega_excluded.size:8d}  {'yes' if f.passivity_repaired else 'no'}")
        lines.append(f"{self.n_states} states")
        return "\n".join(lines)


def connected_components(nodes: list[int], edges: list[tuple[int, int]]) -> list[list[int]]:
    """Return the connected components of the coupling graph."""
    parent = {n: n for n in nodes}

    def root(n: int) -> int:
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    for i, j in edges:
        parent[root(i)] = root(j)
    out: dict[int, list[int]] = {}
    for n in nodes:
        out.setdefault(root(n), []).append(n)
    return list(out.values())


def _diagonal_blocks(a: np.ndarray) -> list[np.ndarray]:
    """Index sets of the diagonal blocks of a block-diagonal (after permutation) square matrix."""
    n = a.shape[0]
    nodes = list(range(n))
    rows, cols = np.nonzero(a)
    return [np.array(g) for g in connected_components(nodes, list(zip(rows.tolist(), cols.tolist())))]
