"""What the plant saw and did, for metrics: a bounded log of samples, applied periods and real-time ticks."""

from __future__ import annotations

import numpy as np

from ..drivers.base import JointReading
from .ring import RingTable

#: How the effort of a period was chosen (the kinds of CommandPolicy.effort()).
KINDS = ("fresh", "late", "slew", "hold", "ramp", "zero")
_KIND_CODE = {k: float(i) for i, k in enumerate(KINDS)}


class PlantLog:
    """What the plant saw and did, for metrics — bounded: the last ``capacity`` samples are kept.

    Samples (one row per published sample), periods (the effort applied after
    each sample and how it was chosen) and, in real time, the wall time and
    lateness of every tick.
    """

    def __init__(self, n_joints: int, capacity: int) -> None:
        self.n = n_joints
        self.capacity = int(capacity)
        self._samples: RingTable | None = None
        self.truth_width = 0
        self._periods = RingTable([("commanded", n_joints), ("kind", 1)], capacity)
        self._ticks = RingTable([("tick_wall", 1), ("lateness", 1)], capacity + 1)

    def add_sample(self, stamp: float, tick: int, reading: JointReading, truth: list[float]) -> None:
        """One published sample: its stamp, index, the driver's reading and the ground truth published."""
        if self._samples is None:
            n = self.n
            self.truth_width = len(truth)
            self._samples = RingTable([("stamp", 1), ("tick", 1), ("t", 1), ("position", n), ("velocity", n),
                                       ("effort", n), ("truth", len(truth))], self.capacity)
        self._samples.append([stamp, float(tick), reading.t, *reading.position.tolist(), *reading.velocity.tolist(),
                              *reading.effort.tolist(), *truth])

    def add_period(self, effort: list[float], kind: str) -> None:
        """The effort applied over one period and its kind (one of :data:`KINDS`)."""
        self._periods.append([*effort, _KIND_CODE[kind]])

    def add_tick(self, wall: float, lateness: float) -> None:
        """A real-time tick: its wall time and how late it fired [s]."""
        self._ticks.append([wall, lateness])

    def _col(self, name: str) -> np.ndarray:
        if self._samples is None:
            return np.zeros((0, self.n)) if name in ("position", "velocity", "effort") else np.zeros(0)
        return self._samples.column(name)

    @property
    def dropped(self) -> int:
        """Samples no longer kept (the run was longer than the capacity)."""
        return self._samples.dropped if self._samples is not None else 0

    stamp = property(lambda self: self._col("stamp"))
    t = property(lambda self: self._col("t"))
    position = property(lambda self: self._col("position"))
    velocity = property(lambda self: self._col("velocity"))
    effort = property(lambda self: self._col("effort"))

    @property
    def tick(self) -> np.ndarray:
        """Sample index k of each kept sample."""
        return self._col("tick").astype(int)

    @property
    def truth(self) -> np.ndarray:
        """Ground truth of each kept sample (no columns on hardware)."""
        if self._samples is None or not self.truth_width:
            return np.zeros((len(self), 0))
        return self._samples.rows()[:, self._samples.slices["truth"]]

    @property
    def commanded(self) -> np.ndarray:
        """Effort applied over each kept period."""
        return self._periods.rows()[:, : self.n]

    @property
    def kind(self) -> list[str]:
        """How the effort of each kept period was chosen."""
        return [KINDS[int(c)] for c in self._periods.column("kind")]

    @property
    def fresh(self) -> np.ndarray:
        """Per period: the command computed for its sample was applied."""
        return self._periods.column("kind") == _KIND_CODE["fresh"]

    @property
    def tick_wall(self) -> np.ndarray:
        """Wall time of each real-time tick [s]."""
        return self._ticks.column("tick_wall")

    @property
    def lateness(self) -> np.ndarray:
        """Lateness of each real-time tick [s]."""
        return self._ticks.column("lateness")

    def __len__(self) -> int:
        return len(self._samples) if self._samples is not None else 0
