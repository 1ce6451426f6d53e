"""
Identification of a stable, passive radiation state-space model from ``A(omega)``, ``B(omega)``.

:func:`fit_radiation` checks the data, keeps the couplings that matter, groups
the coupled modes, and for each group fits every coupling (:mod:`.pole_fit`)
with the weights of :mod:`.weights` on the data that pass :mod:`.screening`,
refits the diagonal couplings with passive residues and enforces the passivity
of the group (:mod:`.passivity`); it then reports the fit quality
(:mod:`.checks`) and stacks the couplings' realizations (:mod:`.basis`) into
one :class:`.state_space.RadiationStateSpace`.  :func:`fit_database` is the fit
of a database, weighted by its motions.  The method is in the package
docstring; arrays are indexed ``[omega, i, j]``, SI units.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ..errors import RadiationFitError
from .checks import r2_score
from .grids import check_omega, fit_grid, kernel_time_grid, passivity_grid
from .kernel import retardation_kernel
from .kramers_kronig import kramers_kronig_added_mass_inf
from .options import DEFAULT_OPTIONS, MOTION_BAND, OMEGA_FIT_MAX, RadiationFitOptions
from .passivity import enforce_passivity
from .pole_fit import PassivityRows, UnitFit, fit_unit
from .screening import outliers, physical_frequencies
from .state_space import CouplingFit, RadiationStateSpace, connected_components
from .weights import fit_weights, group_cost, inverse_impedance, sensitivity_floor

__all__ = ["fit_radiation", "fit_database"]


def fit_radiation(omega: np.ndarray, added_mass: np.ndarray, damping: np.ndarray, added_mass_inf: np.ndarray,
                  wetted_dof: np.ndarray | None = None, *, order: int | Mapping[tuple[int, int], int] = 8,
                  zeta_min: float = 0.05, threshold: float = 1e-6,
                  pole_band: tuple[float, float] | None = None, screen_data: bool = True,
                  mass: np.ndarray | None = None, stiffness: np.ndarray | None = None,
                  motion_band: tuple[float, float] = MOTION_BAND,
                  omega_fit_max: float | None = OMEGA_FIT_MAX,
                  consistent_added_mass_inf: bool = False,
                  options: RadiationFitOptions = DEFAULT_OPTIONS) -> RadiationStateSpace:
    """
    Identify a stable, passive state-space model of the radiation memory ``mu(t)``.

    See the package docstring (:mod:`floating_body_node.core.radiation`) for the model, the
    constraints and the method.

    Parameters
    ----------
    omega : np.ndarray
        (n_omega,) strictly increasing positive frequencies [rad/s].
    added_mass, damping : np.ndarray
        (n_omega, N, N) ``A(omega)``, ``B(omega)`` indexed ``[omega, influenced i, radiating j]``.
    added_mass_inf : np.ndarray
        (N, N) ``A_inf``.
    wetted_dof : np.ndarray or None
        (N,) bool, the modes with hydrodynamic coefficients (the database key);
        None means all.  The other rows and columns are not fitted.
    order : int or mapping
        Number of poles per coupling (>= 2), or ``{(i, j): order}`` with a
        default of 8 for the couplings not listed (``(i, j)`` and ``(j, i)`` share
        their poles; a value given for either is used).
    zeta_min : float
        Lower bound of the damping ratio of every pole, in (0, 1).
    threshold : float
        A coupling ``i != j`` is kept only if ``max_omega |K_ij(i omega)| >=
        threshold * sqrt(max |K_ii| max |K_jj|)`` (the others are zero by
        symmetry, up to BEM round-off).
    pole_band : (float, float) or None
        Bounds of the natural frequencies ``|p|`` of the poles [rad/s]; default
        ``(omega[0], 1.2 omega[-1])``.
    screen_data : bool
        Leave physically impossible data and outliers out of the fit
        (:mod:`.screening`).
    mass, stiffness : np.ndarray or None
        (N, N) generalized mass ``M`` and restoring ``C`` (the database's), both
        or neither.  With them the misfit is weighted by the sensitivity of the
        motions to it (:mod:`.weights`), which is what makes the
        fit reproduce the RAOs; without, by the relative misfit in
        ``motion_band``.
    motion_band : (float, float)
        Without ``mass`` and ``stiffness``: the frequencies [rad/s] where the
        relative misfit weighs 1 (elsewhere ``options.out_of_band_weight``).
    omega_fit_max : float or None
        Data above this frequency [rad/s] are not fitted (None: all are); the
        passivity enforcement still covers all frequencies.
    consistent_added_mass_inf : bool
        Replace ``A_inf`` of the modes whose data resolve it by the value that
        ``A(omega)``, ``B(omega)`` imply (:mod:`.kramers_kronig`); the
        result's ``added_mass_inf`` is the one the model must use with this
        kernel.
    options : RadiationFitOptions
        The tuning constants of the method (:mod:`.options`).

    Returns
    -------
    RadiationStateSpace
        The block-diagonal realization and the per-coupling fit report.

    Raises
    ------
    RadiationFitError
        On inconsistent shapes, bad frequencies or bad options, or when the
        screening leaves fewer than a quarter of the frequencies of a coupling.

    Warns
    -----
    RuntimeWarning
        If the passivity enforcement did not converge (then
        :func:`check_passivity` shows the residual violation).

    """
    omega = np.asarray(omega, dtype=float)
    added_mass = np.asarray(added_mass, dtype=float)
    damping = np.asarray(damping, dtype=float)
    added_mass_inf = np.asarray(added_mass_inf, dtype=float)
    check_omega(omega, allow_zero=False)
    if omega.size < 8:
        raise RadiationFitError(f"fit_radiation: need at least 8 frequencies, found {omega.size}")
    if added_mass.ndim != 3 or added_mass.shape[0] != omega.size or added_mass.shape[1] != added_mass.shape[2]:
        raise RadiationFitError(f"fit_radiation: added_mass must be (n_omega={omega.size}, N, N) "
                                f"[omega, i, j], found {added_mass.shape}")
    n_dof = added_mass.shape[1]
    if damping.shape != added_mass.shape:
        raise RadiationFitError(f"fit_radiation: damping must have the shape of added_mass {added_mass.shape}, "
                                f"found {damping.shape}")
    if added_mass_inf.shape != (n_dof, n_dof):
        raise RadiationFitError(f"fit_radiation: added_mass_inf must be ({n_dof}, {n_dof}), "
                                f"found {added_mass_inf.shape}")
    for name, arr in (("added_mass", added_mass), ("damping", damping), ("added_mass_inf", added_mass_inf)):
        if not np.all(np.isfinite(arr)):
            raise RadiationFitError(f"fit_radiation: {name} has non-finite values")
    wetted = np.ones(n_dof, bool) if wetted_dof is None else np.asarray(wetted_dof, dtype=bool)
    if wetted.shape != (n_dof,):
        raise RadiationFitError(f"fit_radiation: wetted_dof must have {n_dof} flags, found shape {wetted.shape}")
    if not 0.0 < zeta_min < 1.0:
        raise RadiationFitError(f"fit_radiation: zeta_min must be in (0, 1), found {zeta_min}")
    if not threshold >= 0.0:
        raise RadiationFitError(f"fit_radiation: threshold must be >= 0, found {threshold}")
    band = (float(omega[0]), options.pole_band_top_factor * float(omega[-1])) if pole_band is None else \
        (float(pole_band[0]), float(pole_band[1]))
    if not 0.0 < band[0] < band[1] or not np.all(np.isfinite(band)):
        raise RadiationFitError(f"fit_radiation: pole_band must be 0 < low < high [rad/s], found {pole_band}")
    motion_band = (float(motion_band[0]), float(motion_band[1]))
    if not 0.0 <= motion_band[0] < motion_band[1]:
        raise RadiationFitError(f"fit_radiation: motion_band must be 0 <= low < high [rad/s], found {motion_band}")
    in_fit = np.ones(omega.size, bool) if omega_fit_max is None else omega <= omega_fit_max
    if (mass is None) != (stiffness is None):
        raise RadiationFitError("fit_radiation: give both mass and stiffness (for the response weighting) "
                                "or neither")
    sensitivity = None
    if mass is not None:
        mass = np.asarray(mass, dtype=float)
        stiffness = np.asarray(stiffness, dtype=float)
        if mass.shape != (n_dof, n_dof) or stiffness.shape != (n_dof, n_dof):
            raise RadiationFitError(f"fit_radiation: mass and stiffness must be ({n_dof}, {n_dof}), "
                                    f"found {mass.shape} and {stiffness.shape}")
        if not (np.all(np.isfinite(mass)) and np.all(np.isfinite(stiffness))):
            raise RadiationFitError("fit_radiation: mass and stiffness must be finite")
        impedance_inv = inverse_impedance(omega, added_mass, damping, mass, stiffness)
        sensitivity = omega[:, None] * np.abs(np.diagonal(impedance_inv, axis1=1, axis2=2))

    def order_of(i: int, j: int) -> int:
        if isinstance(order, Mapping):
            value = order.get((i, j), order.get((j, i), 8))
        else:
            value = order
        if int(value) != value or value < 2:
            raise RadiationFitError(f"fit_radiation: the order of coupling ({i}, {j}) must be an integer >= 2, "
                                    f"found {value}")
        return int(value)

    added_mass_inf = added_mass_inf.copy()
    if consistent_added_mass_inf:
        top = int(np.flatnonzero(in_fit)[-1])
        for d in np.flatnonzero(wetted):
            b_d = damping[:, d, d]
            if np.abs(b_d).max() > 0 and abs(b_d[top]) <= options.kk_max_tail * np.abs(b_d).max():
                added_mass_inf[d, d] = kramers_kronig_added_mass_inf(omega, added_mass[:, d, d], b_d,
                                                                     (omega[0], omega[top]))[0]
    # each ordered coupling is fitted to its own data (:mod:`.pole_fit`, "Reciprocity")
    k_own = damping + 1j * omega[:, None, None] * (added_mass - added_mass_inf[None])
    b_sym = 0.5 * (damping + np.swapaxes(damping, 1, 2))
    peak = np.abs(k_own).max(axis=0)     # (N, N)

    pairs = []
    for i in range(n_dof):
        if wetted[i] and peak[i, i] > 0.0:
            pairs.append((i, i))
    kept_diag = {i for i, _ in pairs}
    for i in range(n_dof):
        for j in range(i + 1, n_dof):
            if i in kept_diag and j in kept_diag and \
                    max(peak[i, j], peak[j, i]) >= threshold * math.sqrt(peak[i, i] * peak[j, j]):
                pairs.append((i, j))

    dof_scale = np.array([np.abs(b_sym[:, d, d]).max() if d in kept_diag else 1.0 for d in range(n_dof)])
    dof_scale[dof_scale == 0] = 1.0
    grid = passivity_grid(omega, band, zeta_min)
    units: dict[tuple[int, int], UnitFit] = {}
    screened: dict[tuple[int, int], np.ndarray] = {}
    for group in connected_components(sorted(kept_diag), [p for p in pairs if p[0] != p[1]]):
        members = [p for p in pairs if p[0] in group]
        outputs = {(i, j): [(i, j)] if i == j else [(i, j), (j, i)] for i, j in members}
        data = {key: np.array([k_own[:, p, q] for p, q in outputs[key]]) for key in members}
        weights = {key: fit_weights(omega, k_own, outputs[key], motion_band, sensitivity, options) for key in members}
        floor = {key: sensitivity_floor(omega, k_own, outputs[key], options) for key in members}
        physical = {(i, j): physical_frequencies(sorted({i, j}), b_sym, dof_scale, options) if screen_data
                    else np.ones(omega.size, bool) for i, j in members}
        valid = dict(physical)            # the screened data, also above omega_fit_max (for the report)
        fitted: dict[tuple[int, int], UnitFit] = {}
        for _ in range(4 if screen_data else 1):
            used = {key: valid[key] & in_fit for key in members}
            for key in members:
                if used[key].sum() < max(8, omega.size // 4):
                    raise RadiationFitError(
                        f"fit_radiation: only {int(used[key].sum())} of {omega.size} frequencies of coupling "
                        f"{key} pass the data screening (damping matrix positive semi-definite, no "
                        "outliers) and omega_fit_max; the BEM data are not usable: check the mesh and the "
                        "irregular-frequency lid, or pass screen_data=False")
            fitted = {(i, j): fit_unit(i, j, omega, data[(i, j)], weights[(i, j)], used[(i, j)], order_of(i, j),
                                       band, zeta_min, options, fitted.get((i, j))) for i, j in members}
            if not screen_data:
                break
            # outliers are looked for where the fit has data, not where it extrapolates
            new_valid = {key: physical[key] & ~(outliers(unit, omega, data[key], weights[key], options) & in_fit)
                         for key, unit in fitted.items()}
            if all(np.array_equal(new_valid[key], valid[key]) for key in members):
                break
            valid = new_valid
        # passivity (:mod:`.passivity`): the poles of the diagonal couplings are refitted
        # with passive residues, each is made exactly passive, then the group with its pairs
        coarse_grid = fit_grid(omega, band, options)
        for i, j in members:
            if i == j:
                fitted[(i, i)] = fit_unit(i, i, omega, data[(i, i)], weights[(i, i)], fitted[(i, i)].used,
                                          order_of(i, i), band, zeta_min, options, fitted[(i, i)],
                                          PassivityRows(coarse_grid))
                enforce_passivity([i], [fitted[(i, i)]], grid, dof_scale, options)
        if len(members) > 1:
            group_units = [fitted[key] for key in members]
            cost = None if sensitivity is None else \
                group_cost(group_units, omega, data, floor, impedance_inv[:, group][:, :, group])
            enforce_passivity(group, group_units, grid, dof_scale, options, cost)
        units.update(fitted)
        screened.update(valid)

    # report and realization
    t = kernel_time_grid(omega)
    ordered = sorted(list(pairs) + [(j, i) for i, j in pairs if i != j])
    fits, blocks = [], []
    for i, j in ordered:
        unit = units[(min(i, j), max(i, j))]
        model, used = unit.model(i, j), screened[(min(i, j), max(i, j))]
        k_fit = model.response(omega)
        a_fit = added_mass_inf[i, j] + k_fit.imag / omega
        kernel_data = retardation_kernel(omega[used], damping[used, i, j], t, taper_fraction=options.taper_fraction)
        kernel_fit = model.kernel(t)
        fits.append(CouplingFit(
            i=i, j=j, order=model.order,
            r2_kernel=r2_score(kernel_data, kernel_fit),
            r2_kernel_tail=r2_score(retardation_kernel(omega[used], damping[used, i, j], t, taper=False,
                                                       tail=True), kernel_fit),
            r2_added_mass=r2_score(added_mass[used, i, j], a_fit[used]),
            r2_damping=r2_score(damping[used, i, j], k_fit.real[used]),
            poles=model.poles(), passivity_repaired=unit.repaired,
            omega_excluded=omega[~unit.used],
            r2_added_mass_all=r2_score(added_mass[:, i, j], a_fit),
            r2_damping_all=r2_score(damping[:, i, j], k_fit.real)))
        blocks.append((i, j, *model.realization()))
    n_r = sum(blk[2].shape[0] for blk in blocks)
    a = np.zeros((n_r, n_r))
    b = np.zeros((n_r, n_dof))
    c = np.zeros((n_dof, n_r))
    start = 0
    for i, j, ab, bb, cb in blocks:
        s = slice(start, start + bb.size)
        a[s, s] = ab
        b[s, j] = bb
        c[i, s] = cb
        start += bb.size
    return RadiationStateSpace(a=a, b=b, c=c, couplings=tuple(fits), added_mass_inf=added_mass_inf)


def fit_database(db, *, order: int = 8, consistent_added_mass_inf: bool = True,
                 options: RadiationFitOptions = DEFAULT_OPTIONS) -> RadiationStateSpace:
    """
    Return the radiation fit of a :class:`~floating_body_node.core.database.HydroDatabase`, weighted by its motions.

    The database's generalized mass and restoring weight the misfit of each
    coupling by how much it moves the vessel, and ``A_inf`` is made consistent
    with ``A(omega)``, ``B(omega)`` where they resolve it (see
    :func:`fit_radiation`): the time-domain model uses ``M +
    result.added_mass_inf``.  ``options`` are those of :func:`fit_radiation`.
    """
    return fit_radiation(db.omega, db.added_mass, db.radiation_damping, db.added_mass_inf, db.wetted_dof,
                         order=order, mass=db.mass, stiffness=db.stiffness,
                         consistent_added_mass_inf=consistent_added_mass_inf, options=options)
