"""The certified design explorer: every method on one plant, continuous and at the sample period.

For each method (``lipschitz``, ``structured``, ``one-sided``) and each gain
bound κ on a curve (multiples of reference gain norms):

1. observer and state-feedback LMI syntheses at their largest γ (bisection);
2. the output-feedback loop u = −Kx̂ with those gains, certified as a whole
   (:func:`~.loops.output_feedback_loop`, largest γ by bisection);
3. the same three loops at the node period (:mod:`.sampled`).

The largest γ certified *at the sample period with gains within κ* is the
best over the curve's bounds κ′ ≤ κ (a design within κ′ is within κ): the
gains that exploit the whole bound are not the ones that survive sampling.
The thesis route (Sec. 2.5 with its printed T, or the T of the realization
search) is evaluated by its own conditions (2.48)/(2.56) and its gains are
certified at the sample period with the structured description of Φ.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import AssumptionError, LipschitzCtlError
from .loops import PROBLEMS, Problem, output_feedback_loop
from .nonlinearity import Method, NonlinearityBounds
from .qc import Channel, LoopCertificate, certify_loop, channel
from .sampled import sampled_loop
from .search import largest_gamma
from .synthesis import Synthesis, Synthesizer

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ThesisRoute:
    """Sec. 2.5's data: pre-gains, similarities and constants of (2.48)/(2.56)."""

    L1: FloatArray
    K1: FloatArray
    T_o: FloatArray
    T_c: FloatArray
    eps_o: float
    eta_o: float
    eta_c: float


@dataclass(frozen=True)
class PlantSpec:
    """A plant ẋ = Ax + Bu + sΦ(x), y = Cx with unit-scale bounds on Φ and its nominal scale s.

    ``reference_norms`` = (‖L_ref‖, ‖K_ref‖): gain bounds are multiples of
    these (for Example 2.1 the thesis's printed L and K; (1, 1) = absolute).
    """

    name: str
    A: FloatArray
    B: FloatArray
    C: FloatArray
    bounds: NonlinearityBounds
    nominal: float
    period: float
    reference_norms: tuple[float, float] = (1.0, 1.0)
    thesis: ThesisRoute | None = None


@dataclass
class LoopResult:
    """Largest certified γ of one loop, continuous and sampled, with the gains' norms."""

    gamma_cont: float
    gamma_sampled: float
    gain_norms: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        return {"gamma_cont": self.gamma_cont, "gamma_sampled": self.gamma_sampled, **self.gain_norms}


@dataclass
class MethodResult:
    """One method at one gain bound: the three loops and the designs behind them."""

    method: str
    factor: float
    loops: dict[str, LoopResult]
    K: FloatArray | None = None
    L: FloatArray | None = None
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "gain_bound_factor": self.factor,
            **{k.replace("-", "_"): v.as_dict() for k, v in self.loops.items()},
            "K": self.K,
            "L": self.L,
            "seconds": self.seconds,
            "notes": self.notes,
        }


def _largest_fixed(loop_of: Any, start: float, rtol: float) -> tuple[float, LoopCertificate | None]:
    def probe(s: float) -> LoopCertificate | None:
        c = certify_loop(loop_of(s))
        return c if c.certified else None

    r = largest_gamma(probe, start=start, rtol=rtol)
    return r.gamma, r.result


def certify_gains_sampled(
    plant: PlantSpec, problem: Problem, K: FloatArray | None, L: FloatArray | None,
    channel_of: Any, *, start: float, rtol: float,
) -> float:
    """Largest γ at which the sampled loop with fixed gains is certified (0.0 if none)."""
    def loop_of(s: float) -> Any:
        return sampled_loop(problem, plant.A, plant.B, plant.C, K, L, channel_of(s), plant.period)[0]

    return _largest_fixed(loop_of, start, rtol)[0]


def certify_output_feedback(
    plant: PlantSpec, K: FloatArray, L: FloatArray, channel_of: Any, *, start: float, rtol: float
) -> float:
    """Largest γ at which the continuous loop u = −Kx̂ is certified (two channels, one class)."""
    def loop_of(s: float) -> Any:
        ch = channel_of(s)
        return output_feedback_loop(plant.A, plant.B, plant.C, K, L, ch, ch)

    return _largest_fixed(loop_of, start, rtol)[0]


def sampled_method(bounds: NonlinearityBounds, method: Method) -> Method:
    """The description of Φ the sampled re-check uses: the structured one whenever a Jacobian box is known."""
    return "structured" if bounds.has_jacobian else method


def run_method(
    plant: PlantSpec, method: Method, factor: float, *, alpha: float = 0.0, rtol: float = 5e-3, sampled: bool = True
) -> MethodResult:
    """Syntheses, output-feedback certificate and sampled checks for one method at one gain bound."""
    t0 = time.perf_counter()
    kl, kk = factor * plant.reference_norms[0], factor * plant.reference_norms[1]
    start = max(plant.nominal, 1e-3)
    designs: dict[str, Synthesis | None] = {}
    gam: dict[str, float] = {}
    for prob, kb in (("observer", kl), ("state-feedback", kk)):
        syn = Synthesizer(prob, method, plant.A, plant.B, plant.C, plant.bounds,  # type: ignore[arg-type]
                          gain_bound=kb, alpha=alpha)
        r = largest_gamma(syn.solve, start=start, rtol=rtol)
        designs[prob], gam[prob] = r.result, r.gamma
    dl, dk = designs["observer"], designs["state-feedback"]
    L = None if dl is None else dl.gain
    K = None if dk is None else dk.gain

    def ch_of(s: float) -> Channel:
        return channel(plant.bounds, method, s)

    # The sampled re-check of a design uses the sharpest description of Φ known (the Jacobian box
    # when there is one): it certifies the gains, whatever class they were designed for; the
    # n-dimensional channels of the other classes also make Clarabel fail on the RK4-stage loops.
    s_method: Method = sampled_method(plant.bounds, method)

    def ch_sampled(s: float) -> Channel:
        return channel(plant.bounds, s_method, s)

    loops: dict[str, LoopResult] = {}
    notes: list[str] = [f"sampled-data re-check with the {s_method} description of Φ"]
    for prob in PROBLEMS:
        norms: dict[str, float] = {}
        if L is not None and prob != "state-feedback":
            norms["L_norm"] = float(np.linalg.norm(L, 2))
        if K is not None and prob != "observer":
            norms["K_norm"] = float(np.linalg.norm(K, 2))
        if prob == "output-feedback":
            g_c = 0.0 if (K is None or L is None) else certify_output_feedback(
                plant, K, L, ch_of, start=min(gam.values()) or start, rtol=rtol)
        else:
            g_c = gam[prob]
        g_s = 0.0
        need_ok = (prob != "observer" or L is not None) and (prob != "state-feedback" or K is not None) and (
            prob != "output-feedback" or (K is not None and L is not None))
        if sampled and need_ok:
            g_s = certify_gains_sampled(plant, prob, K, L, ch_sampled, start=max(g_c, 1e-3), rtol=rtol)
        loops[prob] = LoopResult(g_c, g_s, norms)
    if K is None or L is None:
        notes.append("a synthesis was infeasible even at the smallest γ probed")
    return MethodResult(method, factor, loops, K, L, time.perf_counter() - t0, notes)


# ----------------------------------------------------------------------------- thesis route


def thesis_route(plant: PlantSpec, *, T_o: FloatArray | None = None, T_c: FloatArray | None = None,
                 rtol: float = 1e-3, sampled: bool = True) -> MethodResult:
    """Sec. 2.5 with the plant's printed data (or the given T's): largest γ satisfying (2.48) / (2.56).

    The output-feedback value is min of the two (Theorem 2.4's separation).
    The gains at the printed γ (the nominal scale) are then certified at the
    sample period with the structured description of Φ (lipschitz without a box).
    """
    from ..lipschitz_design import controller_procedure, observer_procedure

    th = plant.thesis
    if th is None:
        raise AssumptionError("thesis route data", f"plant {plant.name!r} has no Sec. 2.5 data (L1, K1, T, ε, η)")
    t0 = time.perf_counter()
    To = th.T_o if T_o is None else T_o
    Tc = th.T_c if T_c is None else T_c
    lo_o = plant.bounds.lipschitz_transformed(To)
    lo_c = plant.bounds.lipschitz_transformed(Tc)

    def obs(s: float) -> Any:
        try:
            return observer_procedure(plant.A, plant.C, s * lo_o, eps=th.eps_o, eta=th.eta_o, L1=th.L1, T=To)
        except LipschitzCtlError:
            return None

    def ctl(s: float) -> Any:
        try:
            return controller_procedure(plant.A, plant.B, s * lo_c, eta=th.eta_c, K1=th.K1, T=Tc)
        except LipschitzCtlError:
            return None

    ro = largest_gamma(obs, start=plant.nominal, rtol=rtol)
    rc = largest_gamma(ctl, start=plant.nominal, rtol=rtol)
    at_o, at_c = obs(plant.nominal), ctl(plant.nominal)
    notes = []
    L = K = None
    if at_o is not None and at_c is not None:
        L, K = at_o.L, at_c.K
        notes.append(f"at the nominal γ = {plant.nominal:.4g}: γ′_o = {plant.nominal * lo_o:.4g} "
                     f"(margin of (2.48) {at_o.design.margin:.4g}), γ′_c = {plant.nominal * lo_c:.4g} "
                     f"(margin of (2.56) {at_c.design.margin:.4g}) — certified")
    else:
        notes.append(f"the thesis route does not certify the nominal γ = {plant.nominal:.4g}")
    # The printed gains are certified at the sample period with the best description of Φ available
    # (structured if a Jacobian box is known): the thesis's own class ‖T⁻¹ΔΦ‖ ≤ γ′‖T⁻¹Δx‖ couples all
    # stage increments of the RK4 step and is numerically ill-posed for Clarabel.
    best = sampled_method(plant.bounds, "lipschitz")

    def ch_of(s: float) -> Channel:
        return channel(plant.bounds, best, s)

    loops: dict[str, LoopResult] = {}
    cases: tuple[tuple[Problem, float], ...] = (
        ("observer", ro.gamma), ("state-feedback", rc.gamma), ("output-feedback", min(ro.gamma, rc.gamma)))
    for prob, g in cases:
        norms = {}
        if L is not None and prob != "state-feedback":
            norms["L_norm"] = float(np.linalg.norm(L, 2))
        if K is not None and prob != "observer":
            norms["K_norm"] = float(np.linalg.norm(K, 2))
        g_s = 0.0
        if sampled and L is not None and K is not None:
            g_s = certify_gains_sampled(plant, prob, K, L, ch_of, start=max(g, 1e-3), rtol=5e-3)
        loops[prob] = LoopResult(g, g_s, norms)
    return MethodResult("thesis", 0.0, loops, K, L, time.perf_counter() - t0, notes)


# ----------------------------------------------------------------------------- the comparison


@dataclass
class Exploration:
    """Everything ``certify`` reports for one plant."""

    plant: PlantSpec
    gain_bound: float
    methods: list[MethodResult]
    curve: list[MethodResult]
    thesis: MethodResult | None

    def best_sampled(self, method: str, problem: str) -> tuple[float, float]:
        """(largest sampled γ over the curve's bounds ≤ gain_bound, the bound factor that gives it)."""
        cands = [(r.loops[problem].gamma_sampled, r.factor) for r in self.curve + self.methods
                 if r.method == method and r.factor <= self.gain_bound * (1 + 1e-12)]
        return max(cands, default=(0.0, self.gain_bound))


def explore(
    plant: PlantSpec,
    *,
    methods: Sequence[Method] | None = None,
    gain_bound: float = 10.0,
    curve: Sequence[float] = (0.3, 1.0, 3.0),
    alpha: float = 0.0,
    thesis: bool = True,
    rtol: float = 5e-3,
) -> Exploration:
    """Run every method at ``gain_bound`` (× reference norms) and on the γ-vs-gain-bound ``curve``."""
    ms = list(methods) if methods else list(plant.bounds.available_methods())
    main = [run_method(plant, m, gain_bound, alpha=alpha, rtol=rtol) for m in ms]
    cur = [run_method(plant, m, f, alpha=alpha, rtol=rtol) for m in ms for f in curve
           if abs(f - gain_bound) > 1e-12 * gain_bound]
    th = thesis_route(plant) if (thesis and plant.thesis is not None) else None
    return Exploration(plant, gain_bound, main, cur, th)
