"""
A forecast fit in a background thread (or at once), taken at a set step: :class:`FitJob`.

The fit is :meth:`.forecast.DirectForecaster.fit` (or the AR one's) on a copy of the forecaster, so
that the one in use is left as it is until the job is taken.
"""

from __future__ import annotations

import copy
from typing import Callable

import numpy as np

from .background import Background

__all__ = ["FitJob"]


class FitJob:
    """
    A forecast fit on a window of the history with a copy of the forecaster, in a thread or at once.

    ``products(fit, forecaster)`` makes what the fit gives its user (the predictor's tables);
    :meth:`result` gives them and the forecaster that made it (products None if the fit failed),
    waiting for the thread if it still runs.
    """

    def __init__(self, forecaster, window: np.ndarray, count: int, take_at: int, aux: np.ndarray | None,
                 products: Callable, background: bool) -> None:
        self.take_at = int(take_at)
        self._background = background
        holder = forecaster.clone()

        def fit():
            result = holder.fit(window, count) if aux is None else holder.fit(window, count, aux)
            return (None if result is None else products(result, holder)), holder

        self._job = Background(fit, background, "forecast-fit")

    def remade(self, products: Callable) -> "FitJob":
        """
        Return this job with its products remade by ``products(fit, forecaster)`` (new matrices), in a thread after it.

        The fit is not run again; the new job is taken at the same step (not in the background:
        remade there, when taken).
        """
        job = copy.copy(self)
        old = self._job

        def remake():
            made, holder = old.result()
            return (None if made is None else products(made.fit, holder)), holder

        job._job = Background(remake, self._background, "forecast-products", deferred=True)
        return job

    def result(self):
        """Return (the products, or None if the fit failed; the forecaster that made it), waiting for the thread."""
        return self._job.result()
