"""``lipschitz-ctl certify``: which method certifies this plant, for which γ, at the node period.

::

    lipschitz-ctl certify flexible-link --json
    lipschitz-ctl certify flexible-link --methods structured --gain-bound 1
    lipschitz-ctl certify --system config/systems/flexible_link.yaml
    lipschitz-ctl design --system config/systems/flexible_link.yaml --json

For each method: the largest certified γ of the observer, state-feedback and
output-feedback loops, continuous and at the sample period, the gains'
norms; the γ-vs-gain-bound curves (figure); closed-loop simulations of the
sampled loop (as the nodes run it) with Φ scaled to each method's certified
γ (expected to converge) and to 1.3× that (reported either way). See
:mod:`lipschitz_ctl.design.lmi.explorer` for what each number means.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigError

FloatArray = NDArray[np.float64]

#: Curve of gain-bound factors (× reference norms) evaluated besides --gain-bound.
CURVE = (0.3, 1.0, 3.0)
OVERSHOOT = 1.3


@dataclass
class Plant:
    """A plant to certify: the spec plus a unit-scale Φ to simulate with."""

    spec: Any
    phi: Any
    x0: FloatArray


def scenario_plant(name: str) -> Plant:
    """The PlantSpec of a scenario (Example 2.1: thesis data, 1 ms node period)."""
    import control

    from .config import load_scenario_config
    from .design.lmi.explorer import PlantSpec, ThesisRoute
    from .design.lmi.nonlinearity import NonlinearityBounds

    if name != "flexible-link":
        raise ConfigError(f"certify knows the scenario 'flexible-link' (or use --system FILE.yaml), got {name!r}")
    cfg = load_scenario_config(name)
    mc, oc, cc, th = cfg["model"], cfg["observer"], cfg["controller"], cfg["thesis"]
    A, B, C = (np.asarray(mc[k], dtype=float) for k in ("A", "B", "C"))
    lo, hi = np.zeros((4, 4)), np.zeros((4, 4))
    lo[3, 2], hi[3, 2] = -1.0, 1.0  # ∂/∂x₃ of −sin x₃ ∈ [−1, 1]; Φ = γ·(unit shape), γ = phi_gain
    bounds = NonlinearityBounds(4, lo, hi, source="Example 2.1: Φ₄ = −γ sin x₃")
    K1 = np.asarray(control.place(A, B, cc["poles"])) if cc.get("K1") is None else np.asarray(cc["K1"], dtype=float)
    route = ThesisRoute(
        L1=np.asarray(oc["L1"], dtype=float), K1=K1, T_o=np.diag(oc["T"]).astype(float),
        T_c=np.diag(cc["T"]).astype(float), eps_o=float(oc["eps"]), eta_o=float(oc["eta"]), eta_c=float(cc["eta"]),
    )
    ref = (float(np.linalg.norm(np.asarray(th["L"]), 2)), float(np.linalg.norm(np.asarray(th["K"]), 2)))
    spec = PlantSpec(name, A, B, C, bounds, float(mc["phi_gain"]), float(cfg["sim"]["dt"]), ref, route)

    def phi(x: FloatArray) -> FloatArray:
        return np.array([0.0, 0.0, 0.0, -np.sin(x[2])])

    return Plant(spec, phi, np.asarray(cfg["sim"]["x0"], dtype=float))


def system_plant(path: Path) -> Plant:
    """The PlantSpec of a user system file (nominal scale 1: Φ as written)."""
    from .design.lmi.explorer import PlantSpec
    from .design.user_system import load_system

    s = load_system(path)
    spec = PlantSpec(s.name, s.A, s.B, s.C, s.bounds, 1.0, s.period, s.reference_norms, None)
    x0 = np.ones(s.A.shape[0]) if s.box is None else 0.5 * np.minimum(np.abs(s.box[0]), np.abs(s.box[1]))
    return Plant(spec, s.phi if s.phi_text else None, np.minimum(x0, 1.0))


# ----------------------------------------------------------------------------- simulation


def simulate_sampled(plant: Plant, K: FloatArray, L: FloatArray, gamma: float, *, t_final: float) -> dict[str, Any]:
    """The sampled loop as the nodes run it, Φ scaled to γ: x̂(0) = 0, x(0) = plant.x0; final norms."""
    from .controllers.output_feedback import OutputFeedbackController
    from .estimation.lipschitz_observer import LipschitzObserver
    from .integrators import rk4_step

    sp = plant.spec
    n, h = sp.A.shape[0], sp.period
    def phi(x: FloatArray, u: Any = None) -> FloatArray:
        return gamma * np.asarray(plant.phi(x), dtype=float)

    ctl = OutputFeedbackController(K, LipschitzObserver(sp.A, sp.B, sp.C, L, phi, np.zeros(n)))
    x = plant.x0.astype(float).copy()
    steps = round(t_final / h)
    z0 = float(np.linalg.norm(x))
    peak = z0
    for k in range(steps):
        t = k * h
        u = ctl.step(t, h, sp.C @ x)

        def f(tt: float, xx: FloatArray, u: FloatArray = u) -> FloatArray:
            return np.asarray(sp.A @ xx + sp.B @ u + phi(xx), dtype=float)

        for j in range(2):
            x = rk4_step(f, t + j * h / 2, x, h / 2)
        nz = float(np.linalg.norm(x))
        peak = max(peak, nz)
        if not np.isfinite(nz) or nz > 1e6 * max(z0, 1.0):
            break
    err = float(np.linalg.norm(x - ctl.x_hat))
    final = float(np.linalg.norm(x))
    return {"gamma": gamma, "t_final": t_final, "final_norm_x": final, "final_norm_error": err, "peak_norm_x": peak,
            "converged": bool(np.isfinite(final) and final + err <= 1e-2 * z0)}


# ----------------------------------------------------------------------------- the command


def certify_plant(plant: Plant, *, methods: list[str] | None, gain_bound: float, quick: bool,
                  t_final: float, simulate: bool = True) -> dict[str, Any]:
    """Run the explorer and the simulations; a JSON-able result."""
    from .design.lmi.explorer import explore
    from .design.realization import search_realization

    sp = plant.spec
    curve = (1.0,) if quick else CURVE
    ex = explore(sp, methods=methods, gain_bound=gain_bound, curve=curve, rtol=2e-2 if quick else 5e-3)  # type: ignore[arg-type]
    rows = []
    for r in ex.methods:
        d = r.as_dict()
        for prob in ("observer", "output-feedback"):
            g, f = ex.best_sampled(r.method, prob)
            d[prob.replace("-", "_")]["best_sampled_within_bound"] = {"gamma": g, "gain_bound_factor": f}
        rows.append(d)
    out: dict[str, Any] = {
        "plant": sp.name, "nominal_gamma": sp.nominal, "period": sp.period, "gain_bound_factor": gain_bound,
        "reference_norms": {"L": sp.reference_norms[0], "K": sp.reference_norms[1]},
        "bounds": sp.bounds.summary(), "methods": rows,
        "curve": [r.as_dict() for r in sorted(ex.curve + ex.methods, key=lambda r: (r.method, r.factor))],
    }
    if ex.thesis is not None:
        out["thesis_route"] = ex.thesis.as_dict()
        th = sp.thesis
        assert th is not None
        real = {}
        for side, Apre, M, T0, eps, eta in (("observer", sp.A - th.L1 @ sp.C, sp.C, th.T_o, th.eps_o, th.eta_o),
                                            ("controller", sp.A - sp.B @ th.K1, sp.B, th.T_c, 0.0, th.eta_c)):
            rr = search_realization(side, Apre, M, sp.bounds, sp.nominal, eps=eps, eta=eta, T0=T0,  # type: ignore[arg-type]
                                    maxiter=150 if quick else 400)
            real[side] = rr.as_dict()
        from .design.lmi.explorer import thesis_route

        best = thesis_route(sp, T_o=np.asarray(real["observer"]["T"]), T_c=np.asarray(real["controller"]["T"]),
                            sampled=False)
        real["largest_gamma_with_best_T"] = {k.replace("-", "_"): v.gamma_cont for k, v in best.loops.items()}
        out["realization_search"] = real
    sims = []
    if simulate and plant.phi is not None:
        cands = [(r.method, r.factor) for r in ex.methods]
        for r in ex.methods:
            g, f = ex.best_sampled(r.method, "output-feedback")
            src = next((c for c in ex.curve + ex.methods if c.method == r.method and c.factor == f), r)
            if g <= 0 or src.K is None or src.L is None:
                continue
            for mult in (1.0, OVERSHOOT):
                s = simulate_sampled(plant, src.K, src.L, g * mult, t_final=t_final)
                sims.append({"method": r.method, "gain_bound_factor": f, "multiple_of_certified": mult, **s})
        if ex.thesis is not None and ex.thesis.K is not None and ex.thesis.L is not None:
            g = ex.thesis.loops["output-feedback"].gamma_sampled
            for mult in (1.0, OVERSHOOT):
                s = simulate_sampled(plant, ex.thesis.K, ex.thesis.L, g * mult, t_final=t_final)
                sims.append({"method": "thesis", "gain_bound_factor": None, "multiple_of_certified": mult, **s})
        del cands
    out["simulations"] = sims
    return out


def figure(result: dict[str, Any], path: Path) -> Path:
    """γ-vs-gain-bound curves per method (observer/state feedback continuous, output feedback sampled)."""
    from .scenarios.plotting import new_figure, save

    fig, axes = new_figure(3, title=f"{result['plant']}: largest certified γ vs gain bound", height=2.6)
    by: dict[str, list[dict[str, Any]]] = {}
    for r in result["curve"]:
        by.setdefault(r["method"], []).append(r)
    for ax, key, label in zip(axes, ("observer", "state_feedback", "output_feedback"),
                              ("observer γ (continuous)", "state feedback γ (continuous)",
                               "output feedback γ (sampled)"), strict=True):
        field = "gamma_sampled" if key == "output_feedback" else "gamma_cont"
        for m, rows in by.items():
            xs = [r["gain_bound_factor"] for r in rows]
            ys = [max(r[key][field], 1e-3) for r in rows]
            ax.plot(xs, ys, "o-", label=m)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.axhline(result["nominal_gamma"], color="k", lw=0.8, ls=":")
    axes[0].legend()
    return save(fig, path, xlabel="gain bound (× reference norms ‖L_ref‖, ‖K_ref‖)")


def table_rows(result: dict[str, Any]) -> list[list[Any]]:
    """One row per method: γ continuous / sampled for the three loops and the gains' norms."""
    rows = []
    for r in [*result["methods"], *([result["thesis_route"]] if "thesis_route" in result else [])]:
        o, s, f = r["observer"], r["state_feedback"], r["output_feedback"]
        bo = o.get("best_sampled_within_bound", {}).get("gamma", o["gamma_sampled"])
        bf = f.get("best_sampled_within_bound", {}).get("gamma", f["gamma_sampled"])
        rows.append([r["method"], o["gamma_cont"], bo, s["gamma_cont"], s["gamma_sampled"], f["gamma_cont"], bf,
                     o.get("L_norm", float("nan")), s.get("K_norm", float("nan"))])
    return rows


COLUMNS = ["method", "obs γ cont", "obs γ sampled", "SF γ cont", "SF γ sampled", "OF γ cont", "OF γ sampled",
           "‖L‖", "‖K‖"]


def print_table(result: dict[str, Any]) -> None:
    from rich.table import Table

    from .bench import format_cell
    from .reporting import wide_console

    t = Table(title=f"{result['plant']}: largest certified γ (nominal {result['nominal_gamma']:.4g}), "
                    f"gains ≤ {result['gain_bound_factor']:g}× reference, period {result['period'] * 1e3:g} ms")
    for c in COLUMNS:
        t.add_column(c)
    for row in table_rows(result):
        t.add_row(*(format_cell(x) for x in row))
    con = wide_console()
    con.print(t)
    for s in result["simulations"]:
        con.print(f"  simulation {s['method']} at {s['multiple_of_certified']:g}× certified γ = {s['gamma']:.4g}: "
                  f"‖x({s['t_final']:g} s)‖ = {s['final_norm_x']:.3g}, converged: {s['converged']}")


def _plant_from_args(args: argparse.Namespace) -> Plant:
    if args.system is not None:
        return system_plant(args.system)
    if not args.scenario:
        raise ConfigError("give a scenario (flexible-link) or --system FILE.yaml")
    return scenario_plant(args.scenario)


def cmd_certify(args: argparse.Namespace) -> int:
    from .progress import activity
    from .scenarios.base import dumps

    plant = _plant_from_args(args)
    methods = args.methods
    if methods:
        avail = plant.spec.bounds.available_methods()
        bad = [m for m in methods if m not in avail]
        if bad:
            raise ConfigError(f"method(s) {bad} not available for this plant; available: {list(avail)}")
    with activity(f"certify {plant.spec.name}"):
        result = certify_plant(plant, methods=methods, gain_bound=args.gain_bound, quick=args.quick,
                               t_final=args.t_final, simulate=not args.no_sim)
    out = args.out or Path("out") / "certify" / plant.spec.name
    out.mkdir(parents=True, exist_ok=True)
    result["figure"] = str(figure(result, out / "gamma_vs_gain_bound.png"))
    (out / "certify.json").write_text(dumps(result) + "\n")
    if args.json:
        sys.stdout.write(dumps(result) + "\n")
    else:
        print_table(result)
        print(f"figure: {result['figure']}")
    return 0


def design_system(path: Path, *, gain_bound: float, method: str | None) -> dict[str, Any]:
    """``design --system``: the best method's observer and controller gains at the system's nominal Φ."""
    from .design.lmi.synthesis import Synthesizer

    plant = system_plant(path)
    sp = plant.spec
    out: dict[str, Any] = {"plant": sp.name, "bounds": sp.bounds.summary(), "designs": []}
    methods = [method] if method else list(sp.bounds.available_methods())
    for m in methods:
        entry: dict[str, Any] = {"method": m}
        for prob, ref in (("observer", sp.reference_norms[0]), ("state-feedback", sp.reference_norms[1])):
            syn = Synthesizer(prob, m, sp.A, sp.B, sp.C, sp.bounds, gain_bound=gain_bound * ref)  # type: ignore[arg-type]
            res = syn.solve(sp.nominal)
            entry[prob.replace("-", "_")] = None if res is None else {
                "gain": res.gain, "gain_norm": res.check.gain_norm, "P": res.P, "certified": res.check.certified,
                "max_eig": res.check.max_eig, "status": res.status}
        out["designs"].append(entry)
    if not any(e["observer"] and e["state_feedback"] for e in out["designs"]):
        raise ConfigError(f"no method certifies {sp.name} at its nominal Φ with gains ≤ {gain_bound}× reference")
    return out


def add_command(sub: Any) -> None:
    """Add ``certify`` to the CLI."""
    p = sub.add_parser(
        "certify", help="largest certified γ per method (LMI syntheses, thesis route), continuous and sampled",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  lipschitz-ctl certify flexible-link --json\n"
        "  lipschitz-ctl certify flexible-link --methods structured --gain-bound 1\n"
        "  lipschitz-ctl certify --system config/systems/flexible_link.yaml",
    )
    p.add_argument("scenario", nargs="?", help="scenario name (flexible-link)")
    p.add_argument("--system", type=Path, help="a system YAML file instead of a scenario")
    p.add_argument("--methods", nargs="+", choices=["lipschitz", "structured", "one-sided"], help="methods to run")
    p.add_argument("--gain-bound", type=float, default=10.0,
                   help="gain bound as a multiple of the reference gain norms (default 10)")
    p.add_argument("--quick", action="store_true", help="coarser bisection, no curve (for smoke tests)")
    p.add_argument("--no-sim", action="store_true", help="skip the closed-loop simulations")
    p.add_argument("--t-final", type=float, default=20.0, help="simulated time [s] (default 20)")
    p.add_argument("--out", type=Path, help="output directory (default out/certify/<plant>)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_certify)


def report_section(out: Path) -> list[str]:
    """Markdown lines for ``lipschitz-ctl report``: the methods side by side on Example 2.1 (quick run)."""
    from .bench import format_cell, md_cell

    res = certify_plant(scenario_plant("flexible-link"), methods=None, gain_bound=10.0, quick=True, t_final=10.0)
    res["figure"] = str(figure(res, out / "certify" / "gamma_vs_gain_bound.png"))
    lines = ["## Beyond the thesis: certified designs on Example 2.1 (`lipschitz-ctl certify`)", "",
             f"Gains ≤ 10× the printed ‖L‖, ‖K‖; sampled = at the {res['period'] * 1e3:g} ms node period "
             "(quick run: one gain bound; `certify flexible-link` adds the curve). The random-plant benchmark "
             "is `lipschitz-ctl bench --only certify_methods`.", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(md_cell(format_cell(x)) for x in row) + " |" for row in table_rows(res)]
    lines += [""] + [f"- simulation {s['method']} at {s['multiple_of_certified']:g}× certified γ = {s['gamma']:.4g}: "
                     f"converged {s['converged']}" for s in res["simulations"]] + [""]
    return lines
