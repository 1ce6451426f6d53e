"""
Sectional loads in the time domain: outputs of the Cummins model of :mod:`.model`.

The frequency-domain load at a section (:mod:`.sectional`) is the aft part's row
of the equation of motion.  In the time domain the same row reads

``L_s(t) = (M^s + A^s_inf) q'' + mu^s(t) + C^s q - F^s(t)``,
``mu^s(t) = int_0^t K^s(t - tau) q'(tau) dtau``,

with ``M^s``, ``C^s`` the inertia and restoring rows of :func:`.sectional.section_matrices`
(the ``new`` / ``old`` / ``divergence`` formulation of the database), ``A^s``,
``B^s`` the aft panels' radiation pressures and ``F^s`` their incident +
diffracted wave pressures stored by the precompute (``section_*`` keys).  The
extra (tuning) damping of the node is a global force of no given place: it is not
in the sectional loads, as in the frequency domain.

Consistency with the motions
----------------------------
A sectional load is a small difference of large parts (at midship the inertia,
restoring, radiation and wave parts of the vertical shear are 10 to 40 times the
shear), so the time-domain sections must use the *same* radiation and wave
forces as the time-domain motions wherever the two describe the same thing, or a
0.3 % misfit of the motion model's radiation shows as 10 % of a shear.  At the
bow the section modes are combinations ``T`` of the rigid modes (the whole hull
moved rigidly about the section point), so the bow rows are ``T`` times the
rigid rows of the equation of motion.  Each section's rows are therefore split
as ``W (rigid rows of the motion model) + remainder``, with ``W = f T(x)``,
``f`` the fraction of the hull's mass aft of the section (0 at the stern, 1 at
the bow) and ``T(x)`` the rigid motion about the section point:

``L_s = W [A_inf q'' + mu - F] + (M^s + A^s_inf,rem) q'' + mu^s_rem + C^s q - F^s_rem``,

where ``A_inf``, ``mu`` and ``F`` are the motion model's own (its radiation fit
and excitation filter) and only the remainders ``D^s - W D`` (radiation) and
``F^s - W F`` (waves) are fitted here.  At the bow the remainders vanish, and
the loads vanish with them to round-off in the time domain too (the motions
satisfy the model's equation exactly); at the other sections the remainder is
what the rigid share leaves, smaller than the whole.  With the model's
equation of motion, the first bracket equals ``-W [M q'' + B_extra q' + C q]``.

The remainder memory ``mu^s_rem`` is an *output* of the motions: it feeds nothing
back, so, unlike the radiation of :mod:`.radiation`, it needs no passivity, only
stable poles.  Its kernels are fitted in the frequency domain column by column:
for each radiating mode ``j`` one set of poles shared by every load of every
section (vector fitting, Gustavsen & Semlyen 1999, IEEE Trans. Power Delivery
14(3)), so that the number of added states grows with the modes, not with the
sections.  The data are the remainders of ``D(omega) = B(omega) + i omega A(omega)``
in the ``exp(+i omega t)`` form of :mod:`.radiation`, fitted as

``D(s) = K(s) + s A_inf``,  ``K(s) = sum_k r_k / (s - p_k)`` (strictly proper),

so the remainder's ``A_inf`` comes out of the fit, consistent with its
``A(omega)`` and ``B(omega)`` in the band, up to ``omega_fit_max``
(:data:`.radiation.OMEGA_FIT_MAX`).
Each column's order is the smallest of 8, 12, ... ``max_order`` whose largest
misfit, relative to each load's largest value in the band, is below ``tolerance``.

The wave remainder ``F^s_rem(t)`` is the excitation filter's output for extra
input columns (:mod:`.excitation`: the same non-causal FIR as the generalized forces).

Output names are ``<load>@x=<x>`` (:data:`.sectional.LOAD_NAMES`, ``x`` in metres
as ``%g``), in N (shears) and N m (moments); the load of the forward part on the
aft part about the beam axis, body frame, sign convention of :mod:`.sectional`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .database import HydroDatabase
from .errors import FloatingBodyError
from .modes import HULL, rigid_modes
from .radiation import OMEGA_FIT_MAX
from .sectional import (LOAD_NAMES, SectionHydro, _case_section_matrices, _heading_interp, case_from_flexible_database,
                        section_modes)

__all__ = ["output_name", "pole_realization", "vector_fit", "SectionalOutputs", "sectional_outputs"]


def output_name(load: str, x_section: float) -> str:
    """Return the output (and rao column) name of a load at a section: ``vertical_bending_moment@x=0``."""
    return f"{load}@x={float(x_section):g}"


# --------------------------------------------------------------------------- vector fitting


def _pole_basis(s: np.ndarray, poles: Sequence[complex]) -> np.ndarray:
    """
    Return the real basis of strictly proper functions with the poles.

    Real basis (n_s, n) of strictly proper functions with the poles: ``1/(s - p)`` for a real pole,
    ``1/(s - p) + 1/(s - p*)`` and ``i/(s - p) - i/(s - p*)`` for a pair (``p`` with Im > 0).
    """
    cols = []
    for p in poles:
        if p.imag == 0.0:
            cols.append(1.0 / (s - p.real))
        else:
            cols.append(1.0 / (s - p) + 1.0 / (s - np.conj(p)))
            cols.append(1j / (s - p) - 1j / (s - np.conj(p)))
    return np.column_stack(cols)


def pole_realization(poles: Sequence[complex]) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the state-space realisation of the pole basis.

    ``a`` (n, n), ``b`` (n,) with ``(s I - a)^-1 b`` equal to :func:`_pole_basis`: a real pole gives
    ``[p]``, ``[1]``; a pair ``alpha + i beta`` the block ``[[alpha, beta], [-beta, alpha]]``, ``[2, 0]``.
    """
    n = sum(1 if p.imag == 0.0 else 2 for p in poles)
    a = np.zeros((n, n))
    b = np.zeros(n)
    k = 0
    for p in poles:
        if p.imag == 0.0:
            a[k, k], b[k] = p.real, 1.0
            k += 1
        else:
            a[k:k + 2, k:k + 2] = [[p.real, p.imag], [-p.imag, p.real]]
            b[k] = 2.0
            k += 2
    return a, b


def _stable_poles(z: np.ndarray) -> list[complex]:
    """Return the eigenvalues ``z`` as poles: unstable ones reflected, one of each conjugate pair kept."""
    out = []
    for v in z:
        v = complex(-abs(v.real), v.imag)
        if abs(v.imag) <= 1e-9 * abs(v):
            out.append(complex(v.real, 0.0))
        elif v.imag > 0:
            out.append(v)
    return out


def _real_rows(m: np.ndarray) -> np.ndarray:
    return np.vstack([m.real, m.imag])


def vector_fit(omega: np.ndarray, data: np.ndarray, order: int, n_iter: int = 12
               ) -> tuple[list[complex], np.ndarray, np.ndarray]:
    """
    Common-pole fit ``data[:, m] ~ sum_k r_mk phi_k(i omega) + i omega e_m`` (module docstring).

    ``data`` (n_omega, n_resp) complex; each response is scaled by its largest
    value.  Starting poles: ``order / 2`` lightly damped pairs spread over the
    band; ``n_iter`` pole relocations.  Returns the poles, the residues (n_resp,
    order) on :func:`_pole_basis` and the ``s`` coefficients ``e`` (n_resp,).
    """
    omega = np.asarray(omega, dtype=float)
    s = 1j * omega
    scale = np.max(np.abs(data), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    d = data / scale
    n_w, n_resp = d.shape
    beta = np.linspace(omega[0], omega[-1], max(1, order // 2))
    poles: list[complex] = [complex(-0.01 * b, b) for b in beta]
    for _ in range(n_iter):
        phi = _pole_basis(s, poles)
        n = phi.shape[1]
        n_unknown = n_resp * (n + 1) + n
        lhs = np.zeros((2 * n_w * n_resp, n_unknown))
        rhs = np.zeros(2 * n_w * n_resp)
        for m in range(n_resp):
            blk = np.zeros((n_w, n_unknown), dtype=complex)
            blk[:, m * (n + 1):m * (n + 1) + n] = phi
            blk[:, m * (n + 1) + n] = s
            blk[:, n_resp * (n + 1):] = -d[:, m, None] * phi      # the weight sigma(s) - 1
            rows = slice(2 * n_w * m, 2 * n_w * (m + 1))
            lhs[rows] = _real_rows(blk)
            rhs[rows] = np.concatenate([d[:, m].real, d[:, m].imag])
        col = np.linalg.norm(lhs, axis=0)
        col[col == 0] = 1.0
        sigma = (np.linalg.lstsq(lhs / col, rhs, rcond=None)[0] / col)[n_resp * (n + 1):]
        a, b = pole_realization(poles)
        poles = _stable_poles(np.linalg.eigvals(a - np.outer(b, sigma)))   # the zeros of sigma
    phi = _pole_basis(s, poles)
    lhs = _real_rows(np.column_stack([phi, s]))
    col = np.linalg.norm(lhs, axis=0)
    col[col == 0] = 1.0
    sol = np.linalg.lstsq(lhs / col, _real_rows(d), rcond=None)[0] / col[:, None]
    return poles, (sol[:-1] * scale).T, sol[-1] * scale


# --------------------------------------------------------------------------- the outputs


@dataclass(frozen=True)
class SectionalOutputs:
    """
    The sectional loads as linear outputs of the motions, the section memory and the wave pressures.

    ``L = inertia q'' + c x_s + stiffness q - F^s``, ``x_s' = a x_s + b q'``
    (module docstring); one row per output of :attr:`names`.
    """

    x: np.ndarray                 # (n_section,) abscissae [m]
    names: tuple[str, ...]        # (n_out,) ``<load>@x=<x>``
    rigid_share: np.ndarray       # (n_out, N) W: the share of the motion model's rows (rigid columns only)
    mass: np.ndarray              # (n_out, N) M^s, the aft material's inertia [kg, kg m, ...]
    added_mass_inf: np.ndarray    # (n_out, N) A_inf of the radiation remainder's fit
    stiffness: np.ndarray         # (n_out, N) C^s
    a: np.ndarray                 # (n_s, n_s) remainder memory states
    b: np.ndarray                 # (n_s, N)
    c: np.ndarray                 # (n_out, n_s)
    wave: np.ndarray              # (n_omega, n_heading, n_out) F^s - W F per metre of wave, database omegas
    wave_scale: np.ndarray        # (n_out,) largest |F^s| (the whole wave load) over frequencies and headings
    heading_deg: np.ndarray       # (n_heading,)
    fit_error: np.ndarray         # (N,) largest relative misfit of each column's fit in the band
    orders: np.ndarray            # (N,) states of each column

    @property
    def n_outputs(self) -> int:
        """Return the number of sectional outputs (5 per section)."""
        return len(self.names)

    @property
    def inertia(self) -> np.ndarray:
        """``M^s + A_inf,rem`` (n_out, N): the remainder's rows on the accelerations."""
        return self.mass + self.added_mass_inf

    @property
    def n_states(self) -> int:
        """Return the number of section memory states."""
        return self.a.shape[0]

    def excitation(self, heading_deg: float) -> np.ndarray:
        """``F^s - W F`` (n_omega, n_out) at ``heading_deg``, linear between the stored headings."""
        return _heading_interp(self.wave, self.heading_deg, heading_deg)

    def memory_transfer(self, omega: np.ndarray) -> np.ndarray:
        """``c (i omega I - a)^-1 b`` (n_omega, n_out, N), the remainder's fitted ``K(i omega)``."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        eye = np.eye(self.n_states)
        return np.array([self.c @ np.linalg.solve(1j * w * eye - self.a, self.b) for w in omega])

    def coefficients(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the remainder's fitted ``A(omega) = A_inf + Im K / omega`` and ``B = Re K``, (n_omega, n_out, N)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        k = self.memory_transfer(omega)
        return self.added_mass_inf[None] + k.imag / omega[:, None, None], k.real


def rigid_share(case, x_sections: Sequence[float], aft_mass: np.ndarray, n_dof: int) -> np.ndarray:
    """
    ``W = f T(x)`` (5 n_section, N) of the module docstring, on the six rigid columns.

    ``T(x)`` takes the rigid modes (about G, :mod:`.conventions`) to the section
    modes of ``x`` moving the whole hull: found from the displacement fields
    (affine, so a least-squares solve on a few points is exact); ``f`` is
    ``aft_mass`` (n_section,) over the hull's mass.
    """
    rigid = rigid_modes(case.centre_of_gravity)
    pts = np.array([[3.0, -1.0, 2.0], [-7.0, 4.0, -1.5], [11.0, 2.5, 0.5], [-2.0, -6.0, 3.0], [5.0, 7.0, -4.0]])
    basis = np.stack([m.displacement(pts, HULL).ravel() for m in rigid], axis=1)        # (3 n_p, 6)
    axis = case.structure.axis
    out = np.zeros((5 * len(x_sections), n_dof))
    for k, x in enumerate(x_sections):
        target = np.stack([m.displacement(pts, HULL).ravel() for m in section_modes(x, axis)], axis=1)
        t = np.linalg.lstsq(basis, target, rcond=None)[0].T                             # (5, 6)
        out[5 * k:5 * k + 5, :6] = aft_mass[k] / case.total_mass * t
    return out


def database_sections(db: HydroDatabase) -> np.ndarray:
    """Return the sections of a database at which loads are not trivially zero (the free ends left out)."""
    try:
        hydro = SectionHydro.from_database(db)
    except FloatingBodyError:
        return np.zeros(0)
    half = 0.5 * float(db.metadata["case_hull_length"])
    return np.array([x for x in hydro.x if -half + 1e-6 < x < half - 1e-6])


def sectional_outputs(db: HydroDatabase, x_sections: Sequence[float] | None = None,
                      formulation: str | None = None, *, tolerance: float = 5e-3, max_order: int = 20,
                      omega_fit_max: float = OMEGA_FIT_MAX) -> SectionalOutputs | None:
    """
    Return the sectional outputs of ``db`` at ``x_sections`` (default: :func:`database_sections`).

    None if the database has no sectional data (a rigid vessel) and no sections
    are asked for; raises if sections are asked for that it does not hold.
    ``formulation`` defaults to the database's ``restoring_formulation``.
    """
    if x_sections is None:
        x_sections = database_sections(db)
        if len(x_sections) == 0:
            return None
    xs = np.asarray(x_sections, dtype=float)
    if len(xs) == 0:
        return None
    hydro = SectionHydro.from_database(db)
    idx = [hydro.section_index(x) for x in xs]
    if formulation is None:
        formulation = str(db.metadata.get("restoring_formulation", "new"))
    case = case_from_flexible_database(db)
    mats = _case_section_matrices(case, tuple(float(v) for v in hydro.x[idx]), formulation, tuple(db.dof_names))
    n = db.n_dof
    n_out = 5 * len(xs)
    names = tuple(output_name(load, x) for x in xs for load in LOAD_NAMES)
    cols = hydro.columns(db.dof_names)
    mass_rows = mats.mass.reshape(n_out, n)
    share = rigid_share(case, hydro.x[idx], mass_rows[1::5, db.index("heave")], n)     # aft mass from F_z-heave
    whole_added = hydro.added_mass[:, idx][..., cols].reshape(len(db.omega), n_out, n)
    whole_damping = hydro.radiation_damping[:, idx][..., cols].reshape(len(db.omega), n_out, n)
    added = whole_added - np.einsum("oi,wij->woj", share, db.added_mass)
    damping = whole_damping - np.einsum("oi,wij->woj", share, db.radiation_damping)
    band = db.omega <= omega_fit_max
    w = db.omega[band]
    data = damping[band] + 1j * w[:, None, None] * added[band]        # remainder D = B + i omega A, (n_w, n_out, N)
    whole = whole_damping[band] + 1j * w[:, None, None] * whole_added[band]
    blocks_a, blocks_b, blocks_c = [], [], []
    a_inf = np.zeros((n_out, n))
    fit_error = np.zeros(n)
    orders = np.zeros(n, dtype=int)
    for j in range(n):
        d = data[:, :, j]
        peak = np.max(np.abs(d), axis=0)
        # remainders that are round-off (the bow's, or loads a mode does not cause) are not fitted
        of_whole = np.max(np.abs(whole[:, :, j]), axis=0)
        rows = np.flatnonzero((peak > 1e-9 * max(peak.max(), 1e-300)) & (peak > 1e-7 * of_whole))
        if len(rows) == 0:
            continue
        best = None
        for order in range(8, max_order + 1, 4):
            poles, res, e = vector_fit(w, d[:, rows], order)
            fit = _pole_basis(1j * w, poles) @ res.T + 1j * w[:, None] * e
            err = float(np.max(np.abs(fit - d[:, rows]) / peak[rows]))
            if best is None or err < best[0]:
                best = (err, poles, res, e)
            if err <= tolerance:
                break
        err, poles, res, e = best
        a_j, b_j = pole_realization(poles)
        c_j = np.zeros((n_out, len(b_j)))
        c_j[rows] = res
        a_inf[rows, j] = e
        b_full = np.zeros((len(b_j), n))
        b_full[:, j] = b_j
        blocks_a.append(a_j)
        blocks_b.append(b_full)
        blocks_c.append(c_j)
        fit_error[j] = err
        orders[j] = len(b_j)
    n_s = int(orders.sum())
    a = np.zeros((n_s, n_s))
    start = 0
    for blk in blocks_a:
        a[start:start + len(blk), start:start + len(blk)] = blk
        start += len(blk)
    b = np.vstack(blocks_b) if blocks_b else np.zeros((0, n))
    c = np.hstack(blocks_c) if blocks_c else np.zeros((n_out, 0))
    wave = hydro.excitation[:, :, idx].reshape(len(db.omega), len(hydro.heading_deg), n_out)
    scale = np.max(np.abs(wave), axis=(0, 1))
    wave = wave - np.einsum("oi,whi->who", share, db.excitation)
    return SectionalOutputs(xs, names, share, mass_rows, a_inf, mats.stiffness.reshape(n_out, n),
                            a, b, c, wave, scale, np.asarray(hydro.heading_deg, float),
                            fit_error, orders)
