"""Accuracy of the estimator's identification mode (modified LS (5.50)-(5.53) / gradient (5.69)).

Prints one table: for each case and method the identified I, f_v, f_c (mean over the last part
of the run), the rms error of d_hat(t) against d(t) (5.104) and the tracking of the adaptive law
(5.79) fed by the identifier (the closed loop of the estimator node in ``method: ls|gradient``).

Cases: (a) the Megatorque arm with the elbow unpowered (tau2 = 0; the elbow is held by its
Coulomb friction, so the base link is the rigid arm, I_eff = p1 + 2 p3 cos q2), identification
setup of the constant-parameter test; (b) the Sec. 5.2.3 experiment (4 N m for 16 s, then 3 N m)
with the default ``identification`` section of config/megatorque.yaml.

Run: ``.venv/bin/python benchmarks/base_link_identification.py [--seconds 30]``.
"""

from __future__ import annotations

import argparse
import copy
import time
from typing import Any

import numpy as np

from lipschitz_ctl.bench import BenchResult, print_result
from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.controllers.mechanical import AdaptiveBaseController
from lipschitz_ctl.estimation.base_link_identification import BaseLinkIdentifier
from lipschitz_ctl.models.megatorque import MegatorqueParams, base_link_disturbance, base_link_inertia
from lipschitz_ctl.models.megatorque_reference import DesiredTrajectory, ElbowTorqueSchedule
from lipschitz_ctl.models.megatorque_sim import ArmSimulator

CONSTANT_SETUP = {"filter_pole": 50.0, "scales": [0.2, 1.0, 1.0, 1.0]}


def closed_loop(cfg: dict[str, Any], method: str) -> dict[str, np.ndarray]:
    """The 2-ms loop of scenarios.megatorque.run_closed_loop with the identifier as the estimator."""
    params = MegatorqueParams.from_config(cfg)
    sim = ArmSimulator.from_config(cfg)
    traj = DesiredTrajectory.from_config(cfg)
    elbow = ElbowTorqueSchedule.from_config(cfg)
    law = AdaptiveBaseController.from_config(cfg)
    idf = BaseLinkIdentifier.from_config(cfg, algorithm=method)  # type: ignore[arg-type]
    dt = float(cfg["drive"]["control_period"])
    n = round(float(cfg["sim"]["t_final"]) / dt)
    out = {k: np.zeros(n) for k in ("t", "e1", "I", "d", "I_hat", "d_hat", "fv_hat", "fc_hat", "q2")}
    step_s = 0.0
    for k in range(n):
        tk = k * dt
        q, v = sim.measure()
        truth = sim.truth()
        tau_prev = float(truth["tau_applied"][0])  # applied over [t_{k-1}, t_k], as joint state k reports it
        t0 = time.perf_counter()
        est = idf.step(tk, dt, float(q[0]), float(v[0]), tau_prev)
        step_s += time.perf_counter() - t0
        tau2 = elbow(tk)
        tau1 = law.step(tk, dt, float(q[0]), float(v[0]), est)
        x = sim.state
        out["t"][k] = tk
        out["e1"][k] = x[0] - traj.amplitude * np.sin(traj.omega * tk)
        out["I"][k] = base_link_inertia(params, x[1])
        out["d"][k] = base_link_disturbance(params, x[1], x[2], x[3], float(truth["tau_applied"][1]))
        out["q2"][k] = x[1]
        out["I_hat"][k], out["d_hat"][k], out["fv_hat"][k], out["fc_hat"][k] = est.theta_star
        sim.step((tau1, tau2), dt)
    out["step_us"] = np.array([step_s / n * 1e6])
    return out


COLUMNS = ["case", "method", "span [s]", "I_ref", "I_hat", "p-p I", "p-p I_hat", "fv_hat", "fc_hat", "std d",
           "rms d_hat - d", "max |e1|", "µs/step"]


def row(case: str, method: str, r: dict[str, np.ndarray], span: tuple[float, float], i_ref: np.ndarray
        ) -> list[Any]:
    m = (r["t"] >= span[0]) & (r["t"] < span[1])
    d_err = float(np.sqrt(np.mean((r["d_hat"][m] - r["d"][m]) ** 2)))
    return [case, method, f"{span[0]:.0f}-{span[1]:.0f}", float(np.mean(i_ref[m])), float(np.mean(r["I_hat"][m])),
            float(np.ptp(r["I"][m])), float(np.ptp(r["I_hat"][m])), float(np.mean(r["fv_hat"][m])),
            float(np.mean(r["fc_hat"][m])), float(np.std(r["d"][m])), d_err, float(np.max(np.abs(r["e1"][m]))),
            float(r["step_us"][0])]


def run(quick: bool = False, seconds: float | None = None) -> BenchResult:
    seconds = seconds if seconds is not None else (10.0 if quick else 30.0)
    base = load_scenario_config("megatorque", overrides=[f"sim.t_final={seconds}"])
    p = MegatorqueParams.from_config(base)
    rows: list[list[Any]] = []
    a = copy.deepcopy(base)
    a["elbow"]["torques"] = [0.0, 0.0]
    a["identification"].update(CONSTANT_SETUP)
    half = seconds / 2
    for method in ("ls", "gradient"):
        ra = closed_loop(a, method)
        rows.append(row("(a) elbow unpowered", method, ra, (half, seconds), p.p1 + 2 * p.p3 * np.cos(ra["q2"])))
    variants: list[tuple[str, str, dict[str, Any]]] = [
        ("(b) Sec. 5.2.3", "ls", {}),
        ("(b) Sec. 5.2.3", "gradient", {}),
        ("(b) no lag compensation", "gradient", {"lag_compensation": False}),
        ("(b) constant-link setup", "ls", CONSTANT_SETUP),  # I, fv, fc free: not identifiable next to d
    ]
    for case, method, change in variants:
        b = copy.deepcopy(base)
        b["identification"].update(change)
        rb = closed_loop(b, method)
        for span in ((4.0, min(16.0, seconds)), (18.0, seconds)):
            if span[1] > span[0]:
                rows.append(row(case, method, rb, span, rb["I"]))
    return BenchResult(
        title="Estimator identification mode (LS / gradient) in closed loop with (5.79)",
        columns=COLUMNS,
        rows=rows,
        notes=[f"truth: fv = {p.fv1}, fc = {p.fc1}; I_ref = p1 + 2 p3 cos q2 for (a), I(t) (5.103) for (b)"],
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    args = ap.parse_args()
    print_result(run(seconds=args.seconds))


if __name__ == "__main__":
    main()
