"""
Autoregressive forecast of the wave elevation at the origin, with its error structure.

The elevation is sampled finely (``dt``, 0.05 s) but changes over seconds, so
the AR(p) model is fitted on a coarse grid of step ``step_s`` (default 1 s)
aligned on the latest sample, by least squares on the last ``window_s``
seconds.  Forecasts are made on the coarse grid and interpolated to the fine
one by 6-point Lagrange interpolation (two coarse samples before each interval,
three after; the known ones included).  A forecast error is a moving sum of the model's innovations,
``e_c[i] = sum_j psi[i - j] eps[j]`` (``psi`` the AR's impulse response), so a
unit innovation at coarse step ``j`` leaves on the fine grid a shifted copy of
one base pattern (:meth:`ArForecaster.error_pattern`): this is what the
predictor propagates through the vessel to give its uncertainty bands.

Why a 1 s grid: on a 0.25 s grid the elevation (band-limited well below that
grid's Nyquist frequency) is fitted almost exactly, the innovations are tiny,
and the error bands came out at half the errors measured on JONSWAP records;
on a 1 s grid with order 24 (24 s of memory) the predicted forecast-error
standard deviation is within about 10 % of the measured one for Tp = 7 to 10 s
at horizons of 5 to 40 s.  As a guard, the innovation variance is raised, if
needed, so that the model's own long-horizon error variance is at least the
variance of the fitted record (a forecast can not be worse than that).
Arrays are (time,); elevations in metres.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import FloatingBodyError
from .fine_grid import STENCIL_AHEAD, STENCIL_BACK, interpolation_patterns, lagrange_stencil
from .waves import measured_spectrum

__all__ = ["ArFit", "ArForecaster", "DirectFit", "DirectForecaster", "same_fit", "CUTOFFS",
           "SCORE_SPAN_S", "LIMIT_STD", "AUX_MIN_SHARE"]


def _window_needed(order: int, k: int, q: int, n_fine_max: int) -> int:
    """
    Return the fine samples a direct forecaster's fit window must hold, reaching ``n_fine_max`` ahead.

    Those before its first fit (a model of order 12 at most, coarse step ``k``, and the targets every
    ``q`` up to the reach), and one target step.
    """
    n_ahead_fine = (-(-n_fine_max // q) + STENCIL_AHEAD) * q
    return 5 * min(order, 12) * k + n_ahead_fine + 1 + q


class _CoarseState:
    """The forecasters' state: the last ``order`` samples on the coarse grid of ``k`` fine steps."""

    order: int
    k: int
    fit_result: object

    def coarse_state(self, history: np.ndarray, aux: np.ndarray | None = None) -> np.ndarray:
        """
        Return the last ``order`` coarse samples of the fine ``history``, newest first, mean removed.

        They are followed by those of the other sensors the fit uses (``aux`` (n_slots, n) at the same
        steps; see :class:`DirectFit`).
        """
        p, k, fit = self.order, self.k, self.fit_result
        recent = np.asarray(history, dtype=float)[::-1][::k][:p]
        if len(recent) < p:
            recent = np.concatenate([recent, np.full(p - len(recent), fit.mean)])
        parts = [recent - fit.mean]
        for slot, m in zip(getattr(fit, "aux", ()), getattr(fit, "aux_means", ())):
            other = np.asarray(aux[slot], dtype=float)[::-1][::k][:fit.aux_order]
            parts.append(np.concatenate([other, np.full(fit.aux_order - len(other), np.nan)]) - m)
        return np.concatenate(parts)

    def forecast(self, history: np.ndarray, n_fine: int, aux: np.ndarray | None = None) -> np.ndarray:
        """Forecast the next ``n_fine`` fine samples after the end of ``history`` (and ``aux``, the other sensors')."""
        return self.forecast_weights(n_fine) @ self.coarse_state(history, aux) + self.fit_result.mean


@dataclass(frozen=True)
class ArFit:
    """A fitted AR model on the coarse grid: ``eta[i] = sum_k coef[k] eta[i - 1 - k] + eps``."""

    coef: np.ndarray            # (order,)
    sigma: float                # innovation standard deviation [m]
    mean: float                 # removed before fitting [m]
    n_samples: int              # coarse samples used

    @property
    def order_used(self) -> int:
        """The model's order."""
        return len(self.coef)


class ArForecaster(_CoarseState):
    """
    AR(p) elevation forecaster on a coarse grid.

    Parameters
    ----------
    dt
        Fine time step [s] of the elevation samples.
    order
        AR order p (coarse steps).
    step_s
        Coarse step [s]; rounded to a whole number of fine steps.
    window_s
        Length of the history used for a fit [s].

    """

    def __init__(self, dt: float, order: int = 24, step_s: float = 1.0, window_s: float = 600.0) -> None:
        if order < 1:
            raise FloatingBodyError(f"AR order must be >= 1, found {order}")
        self.dt = float(dt)
        self.order = int(order)
        self.k = max(1, int(round(step_s / dt)))
        self.window_s = float(window_s)
        if self.window_s < 4 * self.order * self.k * self.dt:
            raise FloatingBodyError(f"AR fit window {window_s} s is too short for order {order} at step "
                                    f"{self.k * self.dt} s: give at least {4 * order * self.k * dt:.0f} s")
        self.fit_result: ArFit | None = None

    @property
    def n_history(self) -> int:
        """Fine samples of history a fit uses."""
        return int(round(self.window_s / self.dt))

    @property
    def n_first(self) -> int:
        """Fine samples before the first fit."""
        return self.n_history // 2

    @property
    def ready(self) -> bool:
        """True once a model has been fitted."""
        return self.fit_result is not None

    def _coarse(self, history: np.ndarray) -> np.ndarray:
        return np.asarray(history, dtype=float)[::-1][::self.k][::-1]

    def forget(self) -> None:
        """No model (a new stream)."""
        self.fit_result = None

    def clone(self) -> "ArForecaster":
        """Return a copy whose fits leave this one as it is."""
        return copy.copy(self)

    def fit(self, history: np.ndarray, count: int | None = None) -> ArFit | None:
        """Fit on the fine-grid ``history`` ending at now; None (model kept) if too short or degenerate."""
        coarse = self._coarse(history[-self.n_history:])
        p = self.order
        if len(coarse) < 4 * p:
            return None
        mean = float(np.mean(coarse))
        x = coarse - mean
        lags = np.lib.stride_tricks.sliding_window_view(x, p + 1)
        target, regressors = lags[:, -1], lags[:, -2::-1]
        gram = regressors.T @ regressors
        if not np.isfinite(gram).all() or np.trace(gram) <= 0:
            return None
        gram += 1e-8 * np.trace(gram) / p * np.eye(p)
        coef = np.linalg.solve(gram, regressors.T @ target)
        resid = target - regressors @ coef
        dof = max(len(target) - p, 1)
        sigma = float(np.sqrt(resid @ resid / dof))
        self.fit_result = ArFit(coef, sigma, mean, len(coarse))
        psi = self.psi(8 * p + 200)
        implied = sigma ** 2 * float(psi @ psi)
        if np.isfinite(implied) and 0 < implied < np.var(x):
            sigma *= float(np.sqrt(np.var(x) / implied))
            self.fit_result = ArFit(coef, sigma, mean, len(coarse))
        return self.fit_result

    def psi(self, n_coarse: int) -> np.ndarray:
        """Impulse response of the AR model: ``psi[0] = 1``, then the weights of past innovations."""
        impulse = np.zeros(n_coarse)
        impulse[:1] = 1.0
        # psi[i] = sum_j coef[j] psi[i - 1 - j]: the recursion as a filter
        from scipy.signal import lfilter       # 0.5 s to import: at the first fit, not at start-up

        return lfilter([1.0], np.concatenate([[1.0], -self.fit_result.coef]), impulse)

    def _stencil(self, n_fine: int) -> tuple[np.ndarray, np.ndarray, int]:
        """:meth:`_stencil_of`, kept per length (it does not depend on the fit)."""
        cache = self.__dict__.setdefault("_stencils", {})
        if n_fine not in cache:
            cache[n_fine] = self._stencil_of(n_fine)
        return cache[n_fine]

    def _stencil_of(self, n_fine: int) -> tuple[np.ndarray, np.ndarray, int]:
        """
        Interpolation of the fine offsets ``1 .. n_fine`` from the coarse values around them.

        Returns, per fine offset, the coarse offsets of its stencil (n_fine, n_st)
        (shifted by ``n_back`` so that they index an array starting at coarse
        offset ``-n_back``), the Lagrange weights (n_fine, n_st), and ``n_back``.
        """
        n_back = min(STENCIL_BACK, self.order - 1)     # coarse values before offset 0 are in the state
        return (*lagrange_stencil(n_fine, self.k, n_back), n_back)

    def forecast_weights(self, n_fine: int) -> np.ndarray:
        """
        Linear map (n_fine, p) from the coarse state to the next ``n_fine`` fine samples.

        The coarse state is the last ``p`` coarse samples, newest first
        (:meth:`coarse_state`), with the fitted mean removed.
        """
        coef = self.fit_result.coef
        p = self.order
        index, weights, n_back = self._stencil(n_fine)
        n_values = int(index.max()) + 1
        # rows[p - 1 + i]: the coarse value at offset i as a combination of the state (offsets -p+1 .. 0
        # are the state itself, newest first); each later one is the AR recursion of the p before it
        rows = np.zeros((p + n_values - n_back - 1, p))
        rows[:p] = np.eye(p)[::-1]
        for i in range(p, len(rows)):
            rows[i] = coef @ rows[i - 1:i - 1 - p:-1] if i - 1 - p >= 0 else coef @ rows[i - 1::-1]
        values = rows[p - 1 - n_back:]          # values[n_back + i]: offset i
        return np.einsum("so,sop->sp", weights, values[index])

    def error_patterns(self, n_fine: int) -> np.ndarray:
        """
        Fine-grid forecast errors (n_fine, n_innovations) of the independent innovations at each coarse step ahead.

        Each innovation is of its standard deviation ``sigma``.
        """
        base = self.error_pattern(n_fine)
        n_q = -(-n_fine // self.k)
        out = np.zeros((n_fine, n_q))
        for q in range(n_q):
            out[q * self.k:, q] = base[:n_fine - q * self.k]
        return self.fit_result.sigma * out

    def error_pattern(self, n_fine: int) -> np.ndarray:
        """Fine-grid forecast error (n_fine,) left by a unit innovation at the first coarse step ahead."""
        index, weights, n_back = self._stencil(n_fine)
        coarse = np.zeros(int(index.max()) + 1)             # offsets -n_back .. 0 are known: no error
        coarse[n_back + 1:] = self.psi(len(coarse) - n_back - 1)
        return np.sum(weights * coarse[index], axis=1)


#: Singular-value cut-offs, relative to the largest, of the candidate fits of :class:`DirectForecaster`.
#: The first is plain least squares: on a record that is band-limited it forecasts through the directions
#: of tiny variance, with weights that would amplify anything entering them a million-fold (a change of
#: the sea, noise); the others give those directions up.  Each fit takes the candidate whose forecasts
#: from unseen origins erred least over the last :data:`SCORE_SPAN_S`.
CUTOFFS = (1e-13, 1e-6, 1e-3)
#: How far back the forecast errors from unseen origins count [s] (the bands' covariance, the choice).
SCORE_SPAN_S = 600.0
#: Forecasts further from the mean than this many times the record's standard deviation are not of that
#: sea (a Gaussian sea exceeds 4 standard deviations once in some 30,000 samples; a forecast, a
#: conditional mean, less often).
LIMIT_STD = 6.0


#: The segments of the Welch spectrum a fit measures of its window (:attr:`DirectFit.spectrum`) [s].
SPECTRUM_SEGMENT_S = 200.0

#: A sensor besides the reference enters a fit if its regressors are known at this share of the fit's
#: origins and at the latest one (a buoy that stopped or moved leaves the fits at the next refit).
AUX_MIN_SHARE = 0.5


@dataclass(frozen=True)
class DirectFit:
    """
    A fitted direct multi-step predictor.

    ``weights[i] @ state`` is the forecast of the elevation at the ``i``-th target
    offset of :attr:`DirectForecaster.target_offsets` from the coarse state: the last
    ``order`` coarse samples of the reference, newest first, ``mean`` removed, then
    for each sensor of ``aux`` (its slot) its last ``aux_order`` coarse samples,
    newest first, its ``aux_means`` removed (:mod:`.wave_sensors`); ``factor``
    (n_targets, n_components) is a square root of the covariance of those forecast
    errors [m^2] (``factor @ factor.T``), its negligible directions dropped.
    """

    weights: np.ndarray         # (n_targets, order + len(aux) * aux_order)
    factor: np.ndarray          # (n_targets, n_components)
    mean: float                 # removed before fitting [m]
    n_samples: int              # rows (forecast origins) used
    order_used: int             # columns of the reference's block not zero (the order a short history allows)
    cutoff: float = 0.0         # the singular-value cut-off of the candidate chosen (:data:`CUTOFFS`)
    limit: float = np.inf       # [m] a forecast further from ``mean`` is not trusted
    fallback: "DirectFit | None" = None    # the most cautious reference-only candidate, for a state not trusted
    aux: tuple[int, ...] = ()   # the slots of the other sensors whose pasts are regressors
    aux_order: int = 0          # coarse samples of each
    aux_means: tuple[float, ...] = ()     # [m]
    #: the other sensors' own elevations ahead (:attr:`DirectForecaster.forecast_aux`), or None
    sensors: "SensorForecast | None" = None
    #: (omega [rad/s], one-sided spectral density [m^2 s/rad]) of the window's elevation, or None
    spectrum: tuple | None = None

    def trusted(self, states: np.ndarray) -> np.ndarray:
        """
        Whether the forecasts from ``states`` (n, n_state) are known and stay within ``limit``.

        Known: every sensor's samples are there; ``limit`` is checked on every eighth target (the
        forecasts are smooth over the targets).
        """
        if self.fallback is None:
            return np.ones(len(states), dtype=bool)
        finite = np.isfinite(states).all(axis=1)
        near = np.all(np.abs(np.where(finite[:, None], states, 0.0) @ self._checked_t) <= self.limit, axis=1)
        return finite & near

    @cached_property
    def _checked_t(self) -> np.ndarray:
        """Return the weights of every eighth target, transposed (p, n_checked): the targets :meth:`trusted` checks."""
        return np.ascontiguousarray(self.weights[::8].T)


@dataclass(frozen=True)
class SensorForecast:
    """
    The other sensors' own elevations ahead, from the state of the reference and all of them (as :class:`DirectFit`'s).

    ``weights[i]`` (n_targets, order + len(aux) * aux_order) forecasts sensor ``aux[i]`` at the target
    offsets after its latest sample, ``aux_means[i]`` removed; the state's reference block has ``mean``
    removed.  Whichever candidate forecasts the reference, the sensors' come from the joint one.
    """

    weights: tuple[np.ndarray, ...]
    mean: float
    aux: tuple[int, ...]
    aux_order: int
    aux_means: tuple[float, ...]


class DirectForecaster(_CoarseState):
    """
    Direct multi-step least-squares forecaster of the elevation.

    One linear predictor per target offset ahead (every ``target_step_s`` up to the
    longest forecast asked for), from the same regressors (the last ``order`` samples
    on a coarse grid of ``step_s``, aligned on the latest sample), all fitted together
    by least squares over the last ``window_s`` seconds, with forecast origins every
    ``row_step_s``.  The least-squares projection is linear, so a linear function of
    the future elevation (a force, a motion) forecast through these predictors is the
    least-squares forecast of that function from the same regressors.  The fit works
    on the data matrix itself (its singular value decomposition), not on its normal
    equations: a band-limited record is predictable through its directions of small
    variance, which the normal equations would lose to rounding.  Those directions
    are also where a change of the sea or noise is amplified, so each fit keeps the
    candidate of :data:`CUTOFFS` (directions kept) that has forecast best lately.

    The fine samples between targets are interpolated by a 6-point Lagrange stencil
    (2 target offsets before, 3 after; the two before offset 0 are targets too, fitted
    like the others).  The errors' joint covariance comes from the previous fits'
    forecasts from origins they had not seen (prequential), once there are enough of
    them; before that from the fit's own residuals, scaled by the degrees of freedom.

    Parameters
    ----------
    dt
        Fine time step [s] of the elevation samples.
    order
        Regressors: coarse samples back from the latest.
    step_s
        Coarse step of the regressors [s]; a whole number of fine steps.
    window_s
        History used for a fit [s].
    n_fine_max
        The most fine samples ahead a forecast will be asked for.
    row_step_s
        Time between forecast origins in a fit [s].
    target_step_s
        Time between target offsets [s].
    aux_order
        Regressors of each sensor when the other sensors (:mod:`.wave_sensors`) enter a fit: coarse
        samples back from its latest, the reference's included.
    forecast_aux
        Also forecast each other sensor's own elevation from the same state, with the reference's
        (the loads of a short-crested sea read them ahead: :mod:`.sensor_loads`).

    """

    def __init__(self, dt: float, order: int = 300, step_s: float = 1.0, window_s: float = 1800.0, *,
                 n_fine_max: int = 1, row_step_s: float = 0.5, target_step_s: float = 0.25,
                 aux_order: int = 120, forecast_aux: bool = False) -> None:
        if order < 1:
            raise FloatingBodyError(f"forecast order must be >= 1, found {order}")
        self.dt = float(dt)
        self.order = int(order)
        self.k = max(1, int(round(step_s / dt)))
        self.q = max(1, int(round(target_step_s / dt)))
        self.window_s = float(window_s)
        self.row_step = max(1, int(round(row_step_s / dt)))
        self.n_fine_max = max(1, int(n_fine_max))
        self.aux_order = max(0, int(aux_order))
        self.forecast_aux = bool(forecast_aux)
        n_grid = -(-self.n_fine_max // self.q) + STENCIL_AHEAD                 # target offsets ahead
        self.target_offsets = self.q * np.concatenate([-np.arange(STENCIL_BACK, 0, -1), np.arange(1, n_grid + 1)])
        self.n_ahead_fine = n_grid * self.q
        need = _window_needed(self.order, self.k, self.q, self.n_fine_max)
        if self.n_history < need:
            raise FloatingBodyError(
                f"forecast fit window {window_s} s is too short for forecasts {self.n_ahead_fine * dt:g} s ahead "
                f"at step {self.k * dt:g} s: give at least {need * dt:.0f} s (the order it fits is at most a "
                f"fifth of the window's steps)")
        self.forget()

    @property
    def n_history(self) -> int:
        """Fine samples of history a fit uses."""
        return int(round(self.window_s / self.dt))

    @property
    def n_first(self) -> int:
        """Fine samples before the first fit: enough for a model of order 12."""
        return _window_needed(self.order, self.k, self.q, self.n_fine_max) - self.q

    @property
    def ready(self) -> bool:
        """True once a model has been fitted."""
        return self.fit_result is not None

    def reaching(self, n_fine_max: int) -> "DirectForecaster":
        """
        Return a forecaster of the same settings whose forecasts reach ``n_fine_max`` fine samples (no fit yet).

        Its fit window grows to the shortest that holds forecasts that far, if this one's does not (a
        reference sensor far downwave, a filter of a longer lead: met while running, not refused).
        """
        need = _window_needed(self.order, self.k, self.q, max(1, int(n_fine_max)))
        window_s = max(self.window_s, math.ceil(need * self.dt))
        return DirectForecaster(self.dt, self.order, self.k * self.dt, window_s, n_fine_max=n_fine_max,
                                row_step_s=self.row_step * self.dt, target_step_s=self.q * self.dt,
                                aux_order=self.aux_order, forecast_aux=self.forecast_aux)

    def clone(self) -> "DirectForecaster":
        """Return a copy whose fits leave this one as it is."""
        twin = copy.copy(self)
        twin._scores = list(self._scores)
        return twin

    def forget(self) -> None:
        """No model and no record of past forecast errors (a new stream)."""
        self.fit_result: DirectFit | None = None
        # the previous fit's candidates (coefficients, mean, order, latest origin), and per fit since the
        # candidates' errors at the origins they had not seen: (latest origin, [sum e e^T], rows)
        self._candidates: tuple | None = None
        self._scores: list[tuple[int, list, int]] = []

    def fit(self, history: np.ndarray, count: int | None = None, aux: np.ndarray | None = None
            ) -> DirectFit | None:
        """
        Fit on the fine-grid ``history`` ending at now (``count`` samples so far, default its length).

        Return None (model kept) if too short or degenerate.

        ``aux`` (n_slots, len(history)): the other sensors' elevations at the same
        steps (NaN where unknown).  The fit then has two families of candidates,
        the reference's past alone (``order`` coarse samples back) and every sensor
        known enough (:data:`AUX_MIN_SHARE`) with the reference, each ``aux_order``
        back, and keeps the one whose forecasts from unseen origins erred least: a
        sensor that tells nothing costs nothing.
        """
        x = np.asarray(history[-self.n_history:], dtype=float)
        n = len(x)
        count = n if count is None else int(count)
        k, offsets = self.k, self.target_offsets
        last = n - 1 - self.n_ahead_fine                 # the latest origin whose targets are all known
        first_ok = STENCIL_BACK * self.q
        order = min(self.order, (last - first_ok) // (5 * k))
        if order < 1:
            return None
        mean = float(np.mean(x))
        origins = np.arange(last, max((order - 1) * k, first_ok) - 1, -self.row_step)
        columns = np.concatenate([offsets, -k * np.arange(order)])
        z = x[origins[:, None] + columns[None, :]]       # (rows, n_targets + order): targets, then regressors
        if not np.isfinite(z).all():
            return None
        n_t = len(offsets)
        targets, regressors = z[:, :n_t] - mean, z[:, n_t:] - mean
        families = [self._solve(targets, regressors)]
        if families[0] is None:
            return None
        a = None if aux is None or len(aux) == 0 else np.asarray(aux, dtype=float)[:, -n:]
        # with the other sensors, every sensor (the reference too) is read ``aux_order`` back, from
        # origins of their own: the reference's full order beside the others' would leave too few
        # origins per coefficient in the window
        p_joint = min(self.aux_order, order)
        j_origins = np.arange(last, max((p_joint - 1) * k, first_ok) - 1, -self.row_step)
        slots, p_aux, aux_means, blocks = self._aux_blocks(a, j_origins, p_joint, n)
        joint = None
        aux_solved: list = []              # per candidate, the other sensors' own forecasts (forecast_aux)
        if slots:
            blocks = [b - m for b, m in zip(blocks, aux_means)]
            z_j = x[j_origins[:, None] + np.concatenate([offsets, -k * np.arange(p_aux)])[None, :]] - mean
            known = np.isfinite(z_j).all(axis=1) & np.all([np.isfinite(b).all(axis=1) for b in blocks], axis=0)
            aux_targets = []
            if self.forecast_aux:
                # each sensor's own samples at the target offsets after its latest, beside the reference's
                aux_targets = [a[s_][j_origins[:, None] + offsets[None, :]] - m for s_, m in zip(slots, aux_means)]
                known &= np.all([np.isfinite(t).all(axis=1) for t in aux_targets], axis=0)
            joint = (known, np.hstack([z_j[known, n_t:]] + [b[known] for b in blocks]), z_j[known, :n_t])
            solved = self._solve(np.hstack([joint[2]] + [t[known] for t in aux_targets]), joint[1])
            if solved is None:
                slots, p_aux, aux_means = [], 0, []
            else:
                aux_solved = [[c[n_t * (1 + i):n_t * (2 + i)] for i in range(len(aux_targets))] for c in solved]
                families.append([c[:n_t] for c in solved])
        origins = origins + (count - n)                  # sample indices
        self._score(x, a, origins, count - n)
        best, covs = self._choice(n_t, len(families))
        rows = len(origins)
        width = self.order + len(slots) * p_aux

        def made(i: int, fallback: DirectFit | None) -> DirectFit:
            family, j = divmod(i, len(CUTOFFS))
            coef = families[family][j]
            cov = None if covs is None else covs[i]
            if family == 0:
                use_t, use_r, use_rows, w = targets, regressors, rows, self.order
            else:
                use_t, use_r, use_rows, w = joint[2], joint[1], int(joint[0].sum()), width
            if cov is None:
                # the fit's own residuals are smaller than a forecast's error by about n / (n - p), with
                # n counted in coarse steps (origins closer than a step add little)
                resid = use_t - use_r @ coef.T
                n_c = use_rows * self.row_step / k
                cov = resid.T @ resid / use_rows * (n_c / max(n_c - coef.shape[1], 1.0))
            weights = np.zeros((n_t, w))
            n_ref = order if family == 0 else p_aux          # the reference's lags in this family
            weights[:, :n_ref] = coef[:, :n_ref]
            sensors = None
            if aux_solved and aux_solved[j]:
                own = []
                for c in aux_solved[j]:
                    w_aux = np.zeros((n_t, width))
                    w_aux[:, :p_aux], w_aux[:, self.order:] = c[:, :p_aux], c[:, p_aux:]
                    own.append(w_aux)
                sensors = SensorForecast(tuple(own), mean, tuple(slots), p_aux, tuple(aux_means))
            if family == 1:
                weights[:, self.order:] = coef[:, p_aux:]
                return DirectFit(weights, _square_root(cov), mean, use_rows, p_aux, CUTOFFS[j], limit, fallback,
                                 tuple(slots), p_aux, tuple(aux_means), sensors, spectrum)
            return DirectFit(weights, _square_root(cov), mean, use_rows, order, CUTOFFS[j], limit, fallback,
                             sensors=sensors, spectrum=spectrum)

        # a forecast further than this from the mean is not of this sea: the state has entered the
        # directions the chosen candidate amplifies (the sea changed); the most cautious reference-only
        # candidate is used then, and where another sensor's samples are missing
        limit = LIMIT_STD * float(np.sqrt(np.mean(targets[:, -1] ** 2)))
        spectrum = measured_spectrum(x, self.dt, SPECTRUM_SEGMENT_S)
        last = len(CUTOFFS) - 1
        self._candidates = ([c for fam in families for c in fam], mean, order, int(origins[0]),
                            tuple(slots), p_aux, tuple(aux_means))
        self.fit_result = made(best, None if best == last else made(last, None))
        return self.fit_result

    @staticmethod
    def _solve(targets: np.ndarray, regressors: np.ndarray) -> list[np.ndarray] | None:
        """
        Return the least-squares weights (n_targets, n_regressors) of each cut-off of :data:`CUTOFFS`.

        None if the regressors are degenerate.
        """
        u, sv, vt = np.linalg.svd(regressors, full_matrices=False)
        if not (np.isfinite(sv).all() and sv[0] > 0):
            return None
        uty = u.T @ targets
        out = []
        for cutoff in CUTOFFS:
            keep = sv > cutoff * sv[0]
            out.append((vt[keep].T @ (uty[keep] / sv[keep, None])).T)
        return out

    def _aux_blocks(self, a: np.ndarray | None, origins: np.ndarray, p_aux: int, n: int):
        """
        Return the other sensors that enter a fit on the origins ``origins`` (window indices), ``p_aux`` lags each.

        That is their slots, the order used (``p_aux``, 0 if none), their means and regressor blocks
        (rows, p_aux) each.
        """
        if a is None or p_aux < 1 or a.shape[1] != n:
            return [], 0, [], []
        lags = origins[:, None] - self.k * np.arange(p_aux)[None, :]
        slots, means, blocks = [], [], []
        for s_ in range(len(a)):
            block = a[s_][lags]
            ok = np.isfinite(block).all(axis=1)
            if ok[0] and ok.mean() >= AUX_MIN_SHARE:
                slots.append(s_)
                means.append(float(np.mean(a[s_][np.isfinite(a[s_])])))
                blocks.append(block)
        return slots, (p_aux if slots else 0), means, blocks

    def _score(self, x: np.ndarray, a: np.ndarray | None, origins: np.ndarray, shift: int) -> None:
        """
        Keep the previous fit's candidates' errors at the origins they had not seen.

        ``x`` is the fit's window, ``a`` the other sensors' there, ``origins`` sample indices, ``shift``
        that of the window's first sample.  Errors older than :data:`SCORE_SPAN_S` are forgotten.
        """
        if self._candidates is not None:
            candidates, mean, order, last, slots, p_aux, aux_means = self._candidates
            new = origins > last
            rows = origins[new] - shift
            if new.any() and rows.min() - self.k * (order - 1) >= 0:
                targets = x[rows[:, None] + self.target_offsets[None, :]] - mean
                state = x[rows[:, None] - self.k * np.arange(order)[None, :]] - mean
                sums: list = []
                n_ref = len(CUTOFFS)
                for coef in candidates[:n_ref]:
                    err = targets - state @ coef.T
                    sums.append((err.T @ err, len(rows)))
                if len(candidates) > n_ref:
                    blocks = self._scored_blocks(a, rows, slots, p_aux, aux_means)
                    if blocks is not None:
                        known = np.isfinite(blocks).all(axis=1)
                        full = np.hstack([state[known][:, :p_aux], blocks[known]])
                        for coef in candidates[n_ref:]:
                            err = targets[known] - full @ coef.T
                            sums.append((err.T @ err, int(known.sum())))
                self._scores.append((int(origins[0]), sums, int(new.sum())))
        oldest = int(origins[0]) - int(round(SCORE_SPAN_S / self.dt))
        self._scores = [s for s in self._scores if s[0] >= oldest]

    def _scored_blocks(self, a, rows, slots, p_aux, aux_means) -> np.ndarray | None:
        """Return the other sensors' regressors of a previous fit at the window ``rows`` (None if one is gone)."""
        if a is None or max(slots) >= len(a) or rows.min() - self.k * (p_aux - 1) < 0:
            return None
        lags = rows[:, None] - self.k * np.arange(p_aux)[None, :]
        return np.hstack([a[s_][lags] - m for s_, m in zip(slots, aux_means)])

    def _choice(self, n_t: int, n_families: int = 1) -> tuple[int, list | None]:
        """
        Return the candidate whose forecasts from unseen origins erred least lately (per origin).

        Returned with each candidate's errors' covariance; (0, None) while those rest on too few origins
        (5 minutes and twice the targets).  The candidates of the other sensors (``n_families`` 2: this
        fit has them) compete once their own errors are on that many origins.
        """
        rows = sum(s[2] for s in self._scores)
        need = max(2 * n_t, 300.0 / (self.row_step * self.dt))
        if rows < need:
            return 0, None
        n_cand = max(len(s[1]) for s in self._scores)
        sums, counts = [], []
        for i in range(n_cand):
            got = [s[1][i] for s in self._scores if len(s[1]) > i]
            sums.append(sum(g[0] for g in got))
            counts.append(sum(g[1] for g in got))
        if n_cand > len(CUTOFFS) and (n_families < 2 or min(counts[len(CUTOFFS):]) < need):
            n_cand = len(CUTOFFS)
        per_row = [np.trace(sums[i]) / counts[i] for i in range(n_cand)]
        covs = [sums[i] / counts[i] for i in range(n_cand)]
        return int(np.argmin(per_row)), covs

    def _stencil(self, n_fine: int) -> tuple[np.ndarray, np.ndarray]:
        """
        Per fine offset ``1 .. n_fine``: rows of its stencil in the grid values and their Lagrange weights.

        The grid values are at offsets -2q, -q, 0, q, ...; the arrays are (n_fine, 6) each, kept per length.
        """
        cache = self.__dict__.setdefault("_stencils", {})
        if n_fine not in cache:
            if n_fine > self.n_ahead_fine - STENCIL_AHEAD * self.q:
                raise FloatingBodyError(f"a forecast of {n_fine} samples is longer than this forecaster's "
                                        f"{self.n_ahead_fine - STENCIL_AHEAD * self.q}")
            cache[n_fine] = lagrange_stencil(n_fine, self.q, STENCIL_BACK)
        return cache[n_fine]

    def _grid_values(self, rows: np.ndarray, at_zero: np.ndarray) -> np.ndarray:
        """Return the grid values (offsets -2q, -q, 0, q, ...) from the targets' ``rows`` and offset 0's."""
        return np.concatenate([rows[:STENCIL_BACK], at_zero[None], rows[STENCIL_BACK:]])

    def forecast_weights(self, n_fine: int) -> np.ndarray:
        """Linear map (n_fine, order) from the coarse state to the next ``n_fine`` fine samples."""
        index, weights = self._stencil(n_fine)
        values = self._grid_values(self.fit_result.weights, np.eye(self.fit_result.weights.shape[1])[0])
        return np.einsum("so,sop->sp", weights, values[index])

    def aux_forecast_weights(self, n_fine: int) -> tuple[np.ndarray, ...]:
        """Per sensor of the fit's :class:`SensorForecast`: the map (n_fine, width) from the state to its samples."""
        own = getattr(self.fit_result, "sensors", None)
        if own is None:
            return ()
        index, weights = self._stencil(n_fine)
        out = []
        for i, w_aux in enumerate(own.weights):
            latest = np.eye(w_aux.shape[1])[self.order + i * own.aux_order]     # its newest sample, in the state
            out.append(np.einsum("so,sop->sp", weights, self._grid_values(w_aux, latest)[index]))
        return tuple(out)

    def error_patterns(self, n_fine: int) -> np.ndarray:
        """
        Fine-grid forecast errors (n_fine, n_components) of independent unit components.

        The sum of their outer products is the errors' covariance: the targets' errors carried to the
        fine samples by the stencil, then the error of the stencil itself on the sea's elevation
        (:meth:`interpolation_patterns`).
        """
        index, weights = self._stencil(n_fine)
        factor = self.fit_result.factor
        values = self._grid_values(factor, np.zeros(factor.shape[1]))    # offset 0 is known
        targets = np.einsum("so,sop->sp", weights, values[index])
        return np.hstack([targets, self.interpolation_patterns(n_fine)])

    def interpolation_patterns(self, n_fine: int) -> np.ndarray:
        """Return the error of the stencil on the sea's own elevation (:func:`.fine_grid.interpolation_patterns`)."""
        return interpolation_patterns(n_fine, self.q, self.dt, getattr(self.fit_result, "spectrum", None))


def _square_root(cov: np.ndarray, kept: float = 1e-9) -> np.ndarray:
    """
    Return ``f`` with ``f @ f.T`` = the symmetric ``cov``, up to its weakest eigen-directions.

    The eigen-directions left out are those that hold less than ``kept`` of its trace together.
    """
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    w = np.clip(w, 0.0, None)
    tail = np.cumsum(w) <= kept * w.sum()          # eigh's values ascend: the smallest first
    return v[:, ~tail] * np.sqrt(w[~tail])[None, :]


def same_fit(a, b) -> bool:
    """Return whether two fits (:class:`ArFit` or :class:`DirectFit`) are the same model."""
    if type(a) is not type(b) or a.mean != b.mean or a.n_samples != b.n_samples:
        return False
    if isinstance(a, ArFit):
        return a.sigma == b.sigma and np.array_equal(a.coef, b.coef)
    return np.array_equal(a.weights, b.weights) and np.array_equal(a.factor, b.factor)
