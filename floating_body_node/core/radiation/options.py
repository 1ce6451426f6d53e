"""
Tuning constants of the radiation fit, in one frozen options dataclass.

:class:`RadiationFitOptions` holds the numbers that shape the fit but are not
properties of the data: the default pole band, the screening thresholds, the
weights, the Kramers-Kronig tail limit, the passivity grid and margins, the
optimiser's budget.  :func:`.fit.fit_radiation` takes one (``options=``) and
hands it down to every step; :data:`DEFAULT_OPTIONS` is the one it uses
otherwise.  Frequencies are in rad/s; the other fields have no unit.

:data:`MOTION_BAND` and :data:`OMEGA_FIT_MAX` are the defaults of the
``motion_band`` and ``omega_fit_max`` arguments of :func:`.fit.fit_radiation`
(properties of the vessel and of its BEM mesh rather than of the method);
:mod:`..sectional_model` fits its section memory up to the same
``OMEGA_FIT_MAX``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RadiationFitOptions", "DEFAULT_OPTIONS", "MOTION_BAND", "OMEGA_FIT_MAX"]

#: Without mass and stiffness: the band where the relative misfit counts fully [rad/s] (the default of
#: fit_radiation(motion_band=...); :mod:`.weights`).
MOTION_BAND = (0.3, 1.4)
#: Top of the fitted data [rad/s] (the default of fit_radiation(omega_fit_max=...)); above it the
#: crane-barge mesh of 1.25 m panels is marginal.
OMEGA_FIT_MAX = 2.4


@dataclass(frozen=True)
class RadiationFitOptions:
    """
    The tuning constants of :func:`.fit.fit_radiation` (their defaults are the method's).

    Attributes
    ----------
    pole_band_top_factor : float
        Default upper end of the pole band, as a multiple of the top data
        frequency (``fit_radiation(pole_band=None)``).
    taper_fraction : float
        Fraction of ``[0, omega_max]`` over which :func:`.kernel.retardation_kernel`
        tapers ``B`` to zero for the kernel R^2 of the fit report.
    psd_tol : float
        Data screening: smallest eigenvalue allowed for the diagonally scaled
        damping matrix of a group of coupled modes (:mod:`.screening`).
    outlier_sigma : float
        Data screening: a misfit above this many robust standard deviations ...
    outlier_floor : float
        ... and above this fraction of the peak of the data is an outlier.
    out_of_band_weight : float
        Without mass and stiffness: the weight of the relative misfit outside
        ``motion_band`` (:mod:`.weights`) ...
    reference_floor : float
        ... and the floor of its reference magnitude, as a fraction of the peak.
    sensitivity_floor : float
        With mass and stiffness: the weight of the relative misfit added to the
        response sensitivity ...
    sensitivity_band : (float, float)
        ... the band where it counts fully [rad/s] ...
    sensitivity_out_of_band : float
        ... its weight outside ...
    sensitivity_reference_floor : float
        ... and its reference floor.
    kk_max_tail : float
        ``fit_radiation(consistent_added_mass_inf=True)`` replaces ``A_inf`` of a
        mode by its Kramers-Kronig value only where the mode's damping at the top
        of the fitted data has fallen below this fraction of its peak
        (:mod:`.kramers_kronig`).
    fit_passivity_points : int
        Points of the log grid of the passivity rows of the pole fit
        (:func:`.grids.fit_grid`).
    fit_max_nfev : int
        Function evaluations allowed per start of the pole optimisation.
    passivity_margin : float
        Relative margin kept by the passivity enforcement at its cutting planes
        (:mod:`.passivity`).
    passivity_tol : float
        Eigenvalues (of the diagonally scaled Hermitian part) below ``-passivity_tol``
        count as violations.

    """

    pole_band_top_factor: float = 1.2
    taper_fraction: float = 0.1
    psd_tol: float = 1e-3
    outlier_sigma: float = 6.0
    outlier_floor: float = 0.01
    out_of_band_weight: float = 0.1
    reference_floor: float = 0.05
    sensitivity_floor: float = 0.01
    sensitivity_band: tuple[float, float] = (0.2, 1.6)
    sensitivity_out_of_band: float = 0.3
    sensitivity_reference_floor: float = 0.02
    kk_max_tail: float = 0.2
    fit_passivity_points: int = 150
    fit_max_nfev: int = 400
    passivity_margin: float = 1e-3
    passivity_tol: float = 1e-12


#: The options of a fit that is given none.
DEFAULT_OPTIONS = RadiationFitOptions()
