"""Autoregressive forecast of the wave elevation at the origin, with its error structure.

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

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from .errors import FloatingBodyError

#: Coarse samples before and after each coarse interval that interpolate the fine grid: a 6-point
#: Lagrange stencil (quintic).  Linear interpolation over 1 s loses about (omega h)^2 / 12 of the
#: amplitude in the wave band (7 % at Tp 7 s), an error the innovations do not describe: it left
#: about 6 % of each response's std unexplained even with a perfect coarse forecast; the 6-point
#: stencil leaves 0.1 to 0.2 %.
_STENCIL_BACK = 2
_STENCIL_AHEAD = 3


@dataclass(frozen=True)
class ArFit:
    """A fitted AR model on the coarse grid: ``eta[i] = sum_k coef[k] eta[i - 1 - k] + eps``."""

    coef: np.ndarray            # (order,)
    sigma: float                # innovation standard deviation [m]
    mean: float                 # removed before fitting [m]
    n_samples: int              # coarse samples used


class ArForecaster:
    """AR(p) elevation forecaster on a coarse grid.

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
    def ready(self) -> bool:
        """True once a model has been fitted."""
        return self.fit_result is not None

    def _coarse(self, history: np.ndarray) -> np.ndarray:
        return np.asarray(history, dtype=float)[::-1][::self.k][::-1]

    def fit(self, history: np.ndarray) -> ArFit | None:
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
        return lfilter([1.0], np.concatenate([[1.0], -self.fit_result.coef]), impulse)

    def _stencil(self, n_fine: int) -> tuple[np.ndarray, np.ndarray, int]:
        """:meth:`_stencil_of`, kept per length (it does not depend on the fit)."""
        cache = self.__dict__.setdefault("_stencils", {})
        if n_fine not in cache:
            cache[n_fine] = self._stencil_of(n_fine)
        return cache[n_fine]

    def _stencil_of(self, n_fine: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Interpolation of the fine offsets ``1 .. n_fine`` from the coarse values around them.

        Returns, per fine offset, the coarse offsets of its stencil (n_fine, n_st)
        (shifted by ``n_back`` so that they index an array starting at coarse
        offset ``-n_back``), the Lagrange weights (n_fine, n_st), and ``n_back``.
        """
        k = self.k
        n_back = min(_STENCIL_BACK, self.order - 1)     # coarse values before offset 0 are in the state
        offsets = np.arange(-n_back, _STENCIL_AHEAD + 1)
        s = np.arange(1, n_fine + 1)
        i, r = np.divmod(s, k)
        w = (r / k)[:, None]
        weights = np.ones((n_fine, len(offsets)))
        for j, o in enumerate(offsets):
            for m in offsets:
                if m != o:
                    weights[:, j] *= (w[:, 0] - m) / (o - m)
        return i[:, None] + offsets[None, :] + n_back, weights, n_back

    def forecast_weights(self, n_fine: int) -> np.ndarray:
        """Linear map (n_fine, p) from the coarse state to the next ``n_fine`` fine samples.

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

    def coarse_state(self, history: np.ndarray) -> np.ndarray:
        """The last ``p`` coarse samples of the fine ``history``, newest first, mean removed."""
        p, k = self.order, self.k
        recent = np.asarray(history, dtype=float)[::-1][::k][:p]
        if len(recent) < p:
            recent = np.concatenate([recent, np.full(p - len(recent), self.fit_result.mean)])
        return recent - self.fit_result.mean

    def forecast(self, history: np.ndarray, n_fine: int) -> np.ndarray:
        """The next ``n_fine`` fine samples after the end of ``history``."""
        return self.forecast_weights(n_fine) @ self.coarse_state(history) + self.fit_result.mean

    def error_pattern(self, n_fine: int) -> np.ndarray:
        """Fine-grid forecast error (n_fine,) left by a unit innovation at the first coarse step ahead."""
        index, weights, n_back = self._stencil(n_fine)
        coarse = np.zeros(int(index.max()) + 1)             # offsets -n_back .. 0 are known: no error
        coarse[n_back + 1:] = self.psi(len(coarse) - n_back - 1)
        return np.sum(weights * coarse[index], axis=1)
