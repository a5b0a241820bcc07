"""Schema of ``config/flexible-link.yaml`` (Example 2.1, Sec. 2.6)."""

from __future__ import annotations

from typing import Annotated

from .base import Buffer, ScenarioSchema, Section, fail, samples
from .fields import choice, flag, integer, matrix, number, optional, vector

#: The model (2.59) is written for four states: Φ acts on x₃ and enters ẋ₄.
N = 4
#: A sampled Jacobian per sample in the A2.1 check; more than this is minutes of work for no gain.
MAX_LIPSCHITZ_SAMPLES = 100_000
#: Condition number beyond which the design treats the similarity transformation T as singular.
MAX_CONDITION = 1e12

Solution = Annotated[str, choice("antistabilizing", "stabilizing")]
Transform = Annotated[list[float], vector(size=N, gt=0)]
Positive = Annotated[float, number(gt=0)]


class Model(Section):
    A: Annotated[list[list[float]], matrix(rows=N, cols=N)]
    B: Annotated[list[list[float]], matrix(rows=N)]
    C: Annotated[list[list[float]], matrix(cols=N)]
    phi_gain: Annotated[float, number(ge=0)]


class Procedure(Section):
    """What the observer (2.48)-(2.51) and controller (2.56)-(2.58) procedures of Sec. 2.5 share."""

    poles: Annotated[list[float], vector(size=N, lt=0)]
    T: Transform
    gamma_prime: Positive
    eta: Positive
    solution: Solution = "antistabilizing"


class Observer(Procedure):
    L1: Annotated[list[list[float]] | None, optional(matrix(rows=N))] = None
    eps: Positive


class Controller(Procedure):
    K1: Annotated[list[list[float]] | None, optional(matrix(cols=N))] = None


class LipschitzCheck(Section):
    box: Positive
    samples: Annotated[int, integer(ge=1, le=MAX_LIPSCHITZ_SAMPLES)]


class Sim(Section):
    t_final: Positive
    dt: Positive
    plant_substeps: Annotated[int, integer(ge=1, le=1000)]
    sampled: Annotated[bool, flag()] = False
    x0: Annotated[list[float], vector(size=N)]
    xhat0: Annotated[list[float], vector(size=N)]
    settle_fraction: Annotated[float, number(gt=0, lt=1)]


class Thesis(Section):
    """Printed values of Sec. 2.6 (compared with ours in the tables)."""

    delta_o: Positive
    delta_c: Positive
    P_o: Annotated[list[list[float]], matrix(rows=N, cols=N, symmetric=True)]
    L_prime: Annotated[list[list[float]], matrix(rows=N)]
    L: Annotated[list[list[float]], matrix(rows=N)]
    P_c: Annotated[list[list[float]], matrix(rows=N, cols=N, symmetric=True)]
    K_prime: Annotated[list[list[float]], matrix(cols=N)]
    K: Annotated[list[list[float]], matrix(cols=N)]
    K1: Annotated[list[list[float]], matrix(cols=N)]


class Schema(ScenarioSchema):
    model: Model
    observer: Observer
    controller: Controller
    lipschitz_check: LipschitzCheck | None = None
    sim: Sim
    thesis: Thesis

    short_run = ("sim.t_final=0.02",)

    def check(self) -> None:
        m = self.model
        p, nu = len(m.C), len(m.B[0])
        if self.observer.L1 is not None and len(self.observer.L1[0]) != p:
            fail("observer.L1", f"must be {N}x{p} (n x p: p = rows of model.C)",
                 f"{len(self.observer.L1)}x{len(self.observer.L1[0])}")
        if self.controller.K1 is not None and len(self.controller.K1) != nu:
            fail("controller.K1", f"must be {nu}x{N} (m x n: m = columns of model.B)",
                 f"{len(self.controller.K1)}x{N}")
        for key in ("L_prime", "L"):
            got = getattr(self.thesis, key)
            if len(got[0]) != p:
                fail(f"thesis.{key}", f"must be {N}x{p} (n x p, as model.C)", f"{len(got)}x{len(got[0])}")
        for key in ("K_prime", "K", "K1"):
            got = getattr(self.thesis, key)
            if len(got) != nu:
                fail(f"thesis.{key}", f"must be {nu}x{N} (m x n, as model.B)", f"{len(got)}x{N}")
        for key in ("observer.T", "controller.T"):
            diag = (self.observer if key.startswith("observer") else self.controller).T
            if max(diag) > MAX_CONDITION * min(diag):
                fail(key, f"must be a well-conditioned diag(...): max/min <= {MAX_CONDITION:g}", diag)
        s = self.sim
        if s.t_final < s.dt:
            fail("sim.t_final", f"must be >= sim.dt = {s.dt:g} (at least one period)", s.t_final)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final", *, ros: bool = False
                ) -> list[Buffer]:
        # Per run and sample: x, x_hat (n each), u (m) and t, float64; offline two runs (u = 0 and
        # u = -K x_hat), over ROS one; the metrics' norms and differences add ~2n + 8 floats (measured:
        # 245 B per sample for the two offline runs).
        tf = self.sim.t_final if t_final is None else t_final
        n_u = len(self.model.B[0])
        runs = 1 if ros else 2
        per_sample = 8 * (runs * (2 * N + n_u + 1) + 4 * N + 8)
        return [Buffer(((t_key, tf), ("sim.dt", self.sim.dt)), samples(tf, self.sim.dt), per_sample,
                       f"x, x_hat, u per period, {runs} run{'s' if runs > 1 else ''}")]
