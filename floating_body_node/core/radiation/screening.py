"""
The data left out of the radiation fit: physically impossible values and outliers.

Data screening
--------------
BEM data can be wrong at some frequencies (irregular frequencies that the lid
does not remove, meshes too coarse for the shortest waves).  Such points are
not fitted (``fit_radiation(screen_data=True)``), coupling by coupling:

* physically impossible data: the damping matrix of ``(i, j)`` (``B_ii`` alone
  for a diagonal coupling, the 2 x 2 block of ``i`` and ``j`` otherwise), scaled
  to a unit diagonal peak, has an eigenvalue below ``-RadiationFitOptions.psd_tol``:
  a negative radiated power (:func:`physical_frequencies`);
* outliers: a weighted misfit of ``K`` above ``RadiationFitOptions.outlier_sigma``
  robust standard deviations and a misfit above ``RadiationFitOptions.outlier_floor``
  of the peak of ``|K|``, found after a first fit (up to ``omega_fit_max``) and
  refitted without them (up to three times; :func:`outliers`).

:attr:`.state_space.CouplingFit.omega_excluded` lists the frequencies not
fitted (above ``omega_fit_max`` or screened out); the R^2 values are computed on
those that pass the screening (also above ``omega_fit_max``, where the fit
extrapolates), and ``r2_added_mass_all`` / ``r2_damping_all`` on all of them.
On the crane-barge database the screening removes most frequencies above 2.3
rad/s from the off-diagonal couplings (the 2 x 2 damping blocks are slightly
indefinite there, by up to 0.4 % of the scaled damping).
"""

from __future__ import annotations

import numpy as np

from .options import RadiationFitOptions
from .pole_fit import UnitFit

__all__ = ["outliers", "physical_frequencies"]


def outliers(unit: UnitFit, omega: np.ndarray, k_data: np.ndarray, weight: np.ndarray,
             options: RadiationFitOptions) -> np.ndarray:
    """
    Frequencies where the data of ``unit`` (n_out, n_omega) depart from its fit far more than the rest do.

    A point is an outlier if, for one output, its weighted misfit ``weight |K_fit -
    K_data|`` (weights (n_out, n_omega), those of the fit) exceeds
    ``options.outlier_sigma`` robust standard deviations (1.4826 x the median
    over the frequencies used) and its misfit exceeds ``options.outlier_floor``
    of the peak of ``|K_data|``.
    """
    flags = np.zeros(omega.size, bool)
    for model, k, w in zip(unit.models, k_data, weight):
        misfit = np.abs(model.response(omega) - k)
        sigma = 1.4826 * float(np.median((w * misfit)[unit.used]))
        floor = options.outlier_floor * float(np.max(np.abs(k[unit.used])))
        flags |= (w * misfit > options.outlier_sigma * sigma) & (misfit > floor)
    return flags


def physical_frequencies(group: list[int], damping_sym: np.ndarray, dof_scale: np.ndarray,
                         options: RadiationFitOptions) -> np.ndarray:
    """
    Frequencies where the group's damping matrix is positive semi-definite within ``options.psd_tol``.

    The radiated power ``omega^2 xi^H B xi / 2`` cannot be negative, so a
    damping matrix with an eigenvalue below ``-options.psd_tol`` (after scaling its
    diagonal to at most 1 over the band) is a BEM failure (irregular
    frequencies, too coarse a mesh for the wavelength).
    """
    scale = 1.0 / np.sqrt(dof_scale[group])
    block = damping_sym[:, group][:, :, group] * scale[None, :, None] * scale[None, None, :]
    return np.linalg.eigvalsh(block)[:, 0] >= -options.psd_tol
