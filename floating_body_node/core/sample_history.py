"""
The latest elevation samples of the predictor, in one contiguous buffer (windows read as views).

Samples are counted from 0 as the predictor counts them (:mod:`.predictor`); values in metres.
"""

from __future__ import annotations

import copy

import numpy as np

__all__ = ["SampleHistory"]


class SampleHistory:
    """
    A window of the latest samples, contiguous in memory.

    Sample ``s`` (0-based) of ``count`` is at ``_buf[_pos - count + s]``.  After
    :meth:`extend` by ``k`` samples, the ``length`` samples before them are
    still there, so windows ending anywhere in the block can be read
    (:meth:`end_positions`).  Before the first sample the buffer holds zeros.
    """

    def __init__(self, length: int, fill: float = 0.0, zeroed: bool = False) -> None:
        self.length = length
        self.fill = float(fill)
        self._buf = np.full(2 * length, self.fill)
        self._pos = length
        self.count = 0
        #: the same samples with those not known (NaN) as zeros, kept beside (``zeroed``), else this history:
        #: what a sum that counts a sample not known as zero reads (the other sensors' loads)
        self.zeroed: SampleHistory = SampleHistory(length) if zeroed else self

    @classmethod
    def of_window(cls, window: np.ndarray, count: int) -> "SampleHistory":
        """Return a history holding only ``window``, the latest samples when there were ``count``."""
        hist = cls.__new__(cls)
        hist.length = len(window)
        hist._buf = np.array(window, dtype=float)
        hist._pos = hist.length
        hist.count = int(count)
        hist.fill = 0.0
        hist.zeroed = cls.of_window(np.nan_to_num(window), count) if np.isnan(window).any() else hist
        return hist

    def copy(self) -> "SampleHistory":
        """Return an independent copy, with its own buffer."""
        twin = copy.copy(self)
        twin._buf = self._buf.copy()
        twin.zeroed = twin if self.zeroed is self else self.zeroed.copy()
        return twin

    def push(self, value: float) -> None:
        if self._pos == len(self._buf):
            self._make_room(1)
        self._buf[self._pos] = value
        self._pos += 1
        self.count += 1
        if self.zeroed is not self:
            self.zeroed.push(value if value == value else 0.0)

    def extend(self, values: np.ndarray) -> None:
        k = len(values)
        if self._pos + k > len(self._buf):
            self._make_room(k)
        self._buf[self._pos:self._pos + k] = values
        self._pos += k
        self.count += k
        if self.zeroed is not self:
            self.zeroed.extend(np.nan_to_num(values))

    def _make_room(self, k: int) -> None:
        keep = self._buf[self._pos - self.length:self._pos]
        if self.length + k > len(self._buf):
            self._buf = np.full(2 * (self.length + k), self.fill)
        self._buf[:self.length] = keep
        self._pos = self.length

    def segment(self, count: int, n: int) -> np.ndarray:
        """Return a copy of the ``n`` samples up to the one that made ``count``, oldest first."""
        end = int(self.end_positions([count])[0])
        return self._buf[end - n:end].copy()

    def last(self, n: int) -> np.ndarray:
        """Return the last ``n`` samples, oldest first (zeros before the first sample)."""
        return self._buf[self._pos - n:self._pos]

    def end_positions(self, counts: np.ndarray) -> np.ndarray:
        """Buffer index just after the last sample when there were ``counts`` samples."""
        return self._pos - (self.count - np.asarray(counts, dtype=np.int64))

    def windows(self, n: int, counts: np.ndarray) -> np.ndarray:
        """Return the last ``n`` samples at each of ``counts`` (len(counts), n), oldest first (a view if contiguous)."""
        ends = self.end_positions(counts)
        if len(ends) == 1:
            return self._buf[ends[0] - n:ends[0]][None]                     # one window: a plain view
        step = np.diff(ends)
        if len(ends) and step[0] > 0 and np.all(step == step[0]):
            # evenly spaced windows: a strided view of the buffer, no copy
            item = self._buf.strides[0]
            return np.lib.stride_tricks.as_strided(self._buf[ends[0] - n:], (len(ends), n),
                                                   (item * int(step[0] if len(step) else 1), item), writeable=False)
        return self._buf[(ends - n)[:, None] + np.arange(n)[None, :]]

    def coarse(self, counts: np.ndarray, order: int, k: int) -> np.ndarray:
        """Every ``k``-th sample back from the latest at each of ``counts`` (len(counts), order), newest first."""
        ends = self.end_positions(counts)
        return self._buf[ends[:, None] - 1 - k * np.arange(order)[None, :]]
