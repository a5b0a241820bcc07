"""Continuous-time closed loops of ẋ = Ax + Bu + Φ(x), y = Cx as :class:`~.qc.QcLoop`.

* observer (2.50)/(2.25) with gain L: e = x − x̂, ė = (A − LC)e + [Φ(x) − Φ(x̂)];
* state feedback u = −Kx: ẋ = (A − BK)x + Φ(x) (needs Φ(0) = 0);
* output feedback u = −Kx̂ (2.37): z = [x; e],
  ẋ = (A − BK)x + BKe + Φ(x), ė = (A − LC)e + [Φ(x) − Φ(x − e)].

The channel of the state-feedback part is the *sector* version of the
incremental bound (Φ(x) − Φ(0), with Φ(0) = 0); the observer part is
incremental. With u = −Kx̂ the same u enters plant and observer, so Φ may
not depend on u (the nonlinearity is Φ(x)).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .qc import Channel, QcLoop

FloatArray = NDArray[np.float64]
Problem = Literal["observer", "state-feedback", "output-feedback"]
PROBLEMS: tuple[Problem, ...] = ("observer", "state-feedback", "output-feedback")


def observer_loop(A: FloatArray, C: FloatArray, L: FloatArray, ch: Channel) -> QcLoop:
    """ė = (A − LC)e + G p, p constrained with input e (Rajamani 1998, (2.26))."""
    n = A.shape[0]
    loop = QcLoop.new("continuous", n)
    k = loop.add_channel(ch, np.eye(n))
    loop.dyn = (A - L @ C) @ loop.state_block() + ch.G @ loop.select(k)
    return loop


def state_feedback_loop(A: FloatArray, B: FloatArray, K: FloatArray, ch: Channel) -> QcLoop:
    """ẋ = (A − BK)x + G p, p constrained with input x ((2.7) with Φ(0) = 0)."""
    n = A.shape[0]
    loop = QcLoop.new("continuous", n)
    k = loop.add_channel(ch, np.eye(n))
    loop.dyn = (A - B @ K) @ loop.state_block() + ch.G @ loop.select(k)
    return loop


def output_feedback_loop(
    A: FloatArray, B: FloatArray, C: FloatArray, K: FloatArray, L: FloatArray, ch_x: Channel, ch_e: Channel
) -> QcLoop:
    """z = [x; e] under u = −Kx̂ (2.37)–(2.38): two channels, Φ(x) (input x) and Φ(x) − Φ(x̂) (input e)."""
    n = A.shape[0]
    loop = QcLoop.new("continuous", 2 * n)
    Ex = np.hstack([np.eye(n), np.zeros((n, n))])
    Ee = np.hstack([np.zeros((n, n)), np.eye(n)])
    k1 = loop.add_channel(ch_x, Ex)
    k2 = loop.add_channel(ch_e, Ee)
    Z = loop.state_block()
    xdot = (A - B @ K) @ Ex @ Z + B @ K @ Ee @ Z + ch_x.G @ loop.select(k1)
    edot = (A - L @ C) @ Ee @ Z + ch_e.G @ loop.select(k2)
    loop.dyn = np.vstack([xdot, edot])
    return loop
