"""Bounded logs: a fixed-capacity table of float rows and a latency histogram over every event.

A long run must not grow without bound (an in-process run that kept every
sample grew by 1.15 MB/s). :class:`RingTable` preallocates ``capacity`` rows
and overwrites the oldest once full; :class:`LatencyHistogram` keeps
percentiles of every event in constant memory (fixed 1-µs bins up to
``max_s``, an overflow count and the exact maximum).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


#: Rows :class:`RingTable` collects before it writes them into its array in one assignment.
ROW_BLOCK = 64


class RingTable:
    """Rows of ``width`` floats; the last ``capacity`` are kept (oldest overwritten).

    Rows are collected in blocks of :data:`ROW_BLOCK` and written into the preallocated array in one
    assignment (one numpy conversion of a 17-float list cost ~3.4 µs per row, four rows per lockstep
    tick; a block costs ~0.4 µs per row); every read writes the open block first, so what is read is
    always every row appended. Not thread-safe (the nodes append and read on one executor thread).

    Parameters
    ----------
    columns
        ``(name, width)`` of each field, in row order.
    capacity
        Rows kept (>= 1).
    """

    def __init__(self, columns: Sequence[tuple[str, int]], capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"ring capacity must be >= 1, got {capacity}")
        self.columns = [(str(n), int(w)) for n, w in columns]
        self.width = sum(w for _, w in self.columns)
        self.slices: dict[str, slice] = {}
        i = 0
        for name, w in self.columns:
            self.slices[name] = slice(i, i + w)
            i += w
        self.capacity = int(capacity)
        self._data = np.empty((self.capacity, self.width))
        self.appended = 0  # rows ever appended
        self._written = 0  # ... of which in _data
        self._block: list[Sequence[float]] = []

    def append(self, row: Sequence[float]) -> None:
        """Append one row of exactly :attr:`width` floats.

        A list is kept as it is until its block is written (the callers build a fresh one per row);
        any other sequence is copied.

        Raises
        ------
        ValueError
            If the row does not have :attr:`width` values (nothing appended); or, when a block is
            written, if rows of it are not numbers (they are kept as NaN rows, the others as given).
        """
        if len(row) != self.width:
            raise ValueError(f"a row of {len(row)} values for a table of {self.width} columns "
                             f"{[name for name, _ in self.columns]}")
        block = self._block
        block.append(row if type(row) is list else list(row))
        self.appended += 1
        if len(block) >= ROW_BLOCK:
            self._write_block()

    def _write_block(self) -> None:
        block, self._block = self._block, []
        if not block:
            return
        try:
            rows = np.array(block, dtype=float)
        except (TypeError, ValueError):
            rows = np.full((len(block), self.width), np.nan)
            bad = 0
            for i, row in enumerate(block):
                try:
                    rows[i] = row
                except (TypeError, ValueError):
                    rows[i] = np.nan  # the assignment may have stopped half-way
                    bad += 1
            self._store(rows)
            raise ValueError(f"{bad} of the last {len(block)} rows appended to the table were not numbers "
                             "(kept as NaN rows)") from None
        self._store(rows)

    def _store(self, rows: FloatArray) -> None:
        """Write ``rows`` (the oldest first) after the rows already in the array, wrapping around."""
        cap = self.capacity
        m = len(rows)
        keep = rows[m - cap:] if m > cap else rows
        start = (self._written + m - len(keep)) % cap
        first = min(len(keep), cap - start)
        self._data[start:start + first] = keep[:first]
        self._data[:len(keep) - first] = keep[first:]
        self._written += m

    def __len__(self) -> int:
        return min(self.appended, self.capacity)

    @property
    def dropped(self) -> int:
        """Rows overwritten (appended beyond the capacity)."""
        return max(0, self.appended - self.capacity)

    def rows(self) -> FloatArray:
        """The kept rows, oldest first (a copy)."""
        self._write_block()
        n = len(self)
        if self.appended <= self.capacity:
            return self._data[:n].copy()
        k = self.appended % self.capacity
        return np.concatenate([self._data[k:], self._data[:k]])

    def column(self, name: str) -> FloatArray:
        """Field ``name`` of the kept rows, oldest first: shape (n,) for width 1, else (n, width)."""
        sl = self.slices[name]
        out = self.rows()[:, sl]
        return out[:, 0] if sl.stop - sl.start == 1 else out


class LatencyHistogram:
    """Percentiles of every latency in constant memory (1-µs bins up to ``max_s``; exact max and mean)."""

    def __init__(self, max_s: float = 0.1, bin_s: float = 1e-6) -> None:
        self.bin_s = float(bin_s)
        self.nbins = math.ceil(max_s / bin_s)
        self._bins = np.zeros(self.nbins, dtype=np.int64)
        self.count = 0
        self.overflow = 0
        self.max = 0.0
        self._sum = 0.0

    def add(self, seconds: float) -> None:
        """Record one latency [s] (negative values count as 0)."""
        x = seconds if seconds > 0.0 else 0.0
        i = int(x / self.bin_s)
        if i < self.nbins:
            self._bins[i] += 1
        else:
            self.overflow += 1
        self.count += 1
        self._sum += x
        if x > self.max:
            self.max = x

    @property
    def mean(self) -> float | None:
        return self._sum / self.count if self.count else None

    def percentile(self, q: float) -> float | None:
        """The ``q``-th percentile [s] (upper edge of its bin; the max if it falls in the overflow)."""
        if not self.count:
            return None
        rank = max(1, math.ceil(q / 100.0 * self.count))
        cum = np.cumsum(self._bins)
        i = int(np.searchsorted(cum, rank))
        if i >= self.nbins:
            return self.max
        return min((i + 1) * self.bin_s, self.max)
