"""Sec. 5.2.3 offline: the full 30-s adaptive and ideal runs, and the scenario's outputs (short horizon)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.cli import main
from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.scenarios import get_scenario
from lipschitz_ctl.scenarios.megatorque import adaptation_off_metrics, run_closed_loop, tracking_metrics

CFG = load_scenario_config("megatorque")


@pytest.fixture(scope="module")
def full_runs():
    return run_closed_loop(CFG, "adaptive"), run_closed_loop(CFG, "ideal")


def test_full_experiment_meets_the_thesis_numbers(full_runs) -> None:
    ad, ideal = full_runs
    m_ad, m_id = tracking_metrics(ad), tracking_metrics(ideal)
    assert m_ad["peak_abs_e1"] < 0.04  # thesis: < 0.04 rad after the first cycle
    assert m_id["peak_abs_e1"] <= m_ad["peak_abs_e1"]  # ideal controller not worse
    assert m_ad["peak_abs_tau1"] <= 240.0 and m_id["peak_abs_tau1"] <= 240.0
    assert m_ad["peak_abs_tau1_applied"] <= 240.0 and m_ad["tau1_saturated_time"] < 0.05  # start transient only
    assert len(m_ad["peak_abs_e1_per_second"]) == 30
    after = ad.t >= 2.0
    assert np.mean(ad.I_true[after]) == pytest.approx(3.15, abs=0.01)
    assert np.ptp(ad.I_true[after]) == pytest.approx(0.11, abs=0.005)
    phase1 = (ad.t >= 12) & (ad.t < 16)
    phase2 = ad.t >= 26
    assert np.mean(ad.qd[phase1, 1]) == pytest.approx(20.0, rel=0.1)
    assert np.mean(ad.qd[phase2, 1]) == pytest.approx(6.0, rel=0.1)
    assert 0.5 * np.ptp(ad.d_true[phase1]) == pytest.approx(50.0, rel=0.25)
    lower = np.array(CFG["estimator"]["lower"])
    upper = np.array(CFG["estimator"]["upper"])
    assert ad.theta_hat is not None
    assert np.all((ad.theta_hat > lower) & (ad.theta_hat < upper))
    # the tracking error drops once the elbow slows down (16 s onwards), as in the experiment
    per_s = m_ad["peak_abs_e1_per_second"]
    assert max(per_s[20:]) < max(per_s[2:16])


def test_faster_adaptation_beats_frozen_estimator() -> None:
    cfg = copy.deepcopy(CFG)
    cfg["sim"]["t_final"] = 8.0
    frozen = copy.deepcopy(cfg)
    frozen["estimator"]["gamma1"] = [0.0] * 6
    fast = copy.deepcopy(cfg)
    fast["estimator"]["gamma1"] = CFG["sim"]["fast_gamma1"]
    off = tracking_metrics(run_closed_loop(frozen, "adaptive"))
    on = tracking_metrics(run_closed_loop(fast, "adaptive"))
    assert on["rms_e1"] < 0.8 * off["rms_e1"]


def test_simulate_writes_figures_and_metrics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "mt"
    rc = main([
        "simulate", "megatorque", "--out", str(out), "--json",
        "--set", "sim.t_final=3", "--set", "elbow.switch_times=[2.0]",
        "--set", "sim.phase1_window=[1.0,2.0]", "--set", "sim.phase2_window=[2.5,3.0]",
    ])
    assert rc == 0
    m = json.loads(capsys.readouterr().out)
    for key in ("peak_abs_e1", "rms_e1", "peak_abs_e1_per_second", "peak_abs_tau1"):
        assert key in m["adaptive"] and key in m["ideal"]
    for key in ("I_mean", "I_peak_to_peak", "d_amplitude", "elbow_speed_phase1", "elbow_speed_phase2",
                "estimates_in_box", "no_adaptation", "fast_adaptation", "adaptation_effect", "adaptation_off",
                "local_polynomial_fit"):
        assert key in m
    assert m["estimates_in_box"] is True
    off = m["adaptation_off"]
    for label in ("printed", "documented"):
        for key in ("gamma1", "peak_abs_e1", "rms_e1", "rms_ratio", "peak_ratio", "I_hat_mean", "d_hat_rms_error"):
            assert key in off[label]
        assert off[label]["rms_ratio"] == pytest.approx(off[label]["rms_e1"] / off["gamma1_zero"]["rms_e1"])
    assert off["printed"]["gamma1"] == CFG["estimator"]["gamma1"]
    assert set(off["printed"]["I0_drift_terms"]) >= {"restoring", "rectification", "reset", "total_change"}
    assert off["printed"]["rms_e1"] == m["adaptive"]["rms_e1"]
    assert off["gamma1_zero"]["rms_e1"] == m["no_adaptation"]["rms_e1"]
    assert len(m["adaptive"]["peak_abs_e1_per_second"]) == 3
    pngs = sorted(p.name for p in out.glob("fig5_*.png"))
    assert len(pngs) == 7 and pngs[0].startswith("fig5_10") and pngs[-1].startswith("fig5_9")
    assert (out / "comparison.json").is_file()


def test_registered_with_ros_run() -> None:
    sc = get_scenario("megatorque")
    from lipschitz_ctl.runtime.registry import get_runtime

    assert sc.simulate is not None and get_runtime(sc.name).name == "megatorque"


def test_unknown_controller_kind_is_rejected() -> None:
    with pytest.raises(ConfigError, match="controller kind must be 'adaptive' or 'ideal', got 'pid'"):
        run_closed_loop(CFG, "pid")  # type: ignore[arg-type]


def test_documented_gains_make_the_estimator_matter_on_the_arm() -> None:
    # With sim.documented_gamma1 (d-channel fast enough for d(t) at ~20 rad/s) turning adaptation off
    # degrades tracking several times over and d_hat follows d(t); I is not adapted and must stay at theta0
    # exactly (the old radial retraction moved it when d0 reached its bound).
    cfg = copy.deepcopy(CFG)
    cfg["sim"]["t_final"] = 8.0
    frozen = copy.deepcopy(cfg)
    frozen["estimator"]["gamma1"] = [0.0] * 6
    doc = copy.deepcopy(cfg)
    doc["estimator"]["gamma1"] = CFG["sim"]["documented_gamma1"]
    off_tr, on_tr = run_closed_loop(frozen, "adaptive"), run_closed_loop(doc, "adaptive")
    lower = np.array(CFG["estimator"]["lower"])
    upper = np.array(CFG["estimator"]["upper"])
    block = adaptation_off_metrics(off_tr, [(doc["estimator"]["gamma1"], on_tr)], lower, upper, labels=("documented",))
    m = block["documented"]
    assert m["rms_ratio"] < 0.5 and m["peak_ratio"] < 0.5
    assert m["rms_e1"] == pytest.approx(tracking_metrics(on_tr)["rms_e1"])
    assert block["gamma1_zero"]["rms_e1"] == pytest.approx(tracking_metrics(off_tr)["rms_e1"])
    assert m["d_hat_rms_error"] < 0.5 * m["d_std"]
    assert m["estimates_in_box"]
    assert on_tr.theta_hat is not None
    assert np.all(on_tr.theta_hat[:, 0] == CFG["estimator"]["theta0"][0])
    assert np.all(on_tr.theta_hat[:, 1] == 0.0)


def test_local_polynomial_fit_against_closed_forms() -> None:
    # Synthetic trace: elbow parked at q2 = pi/2 (I constant, dI/dt = 0) and d(t) = 30 t^2, whose first-order
    # Taylor residual on a window is exactly 30 (t - t0)^2 and whose best line leaves the LS residual of tau^2.
    from lipschitz_ctl.models.megatorque import MegatorqueParams
    from lipschitz_ctl.scenarios.megatorque import ClosedLoopTrace, local_polynomial_fit

    dt, n = 0.002, 2000
    t = np.arange(n) * dt
    z2 = np.zeros((n, 2))
    q = np.column_stack([np.zeros(n), np.full(n, np.pi / 2)])
    params = MegatorqueParams()
    tr = ClosedLoopTrace(t=t, q=q, qd=z2, q_meas=q, qd_meas=z2, qd1_desired=np.zeros(n), tau_cmd=z2,
                         tau_applied=z2, I_true=np.full(n, params.p1 - params.p2), d_true=30.0 * t**2,
                         theta_hat=None, theta_star=None)
    fit = local_polynomial_fit(tr, params, 0.1, [1.0, 3.0])
    tau = np.arange(50) * dt
    line = np.polynomial.polynomial.polyfit(tau, 30.0 * tau**2, 1)
    assert fit["I_taylor_residual_rms"] == 0.0 and fit["I_best_line_residual_rms"] < 1e-12
    assert fit["d_taylor_residual_rms"] == pytest.approx(np.sqrt(np.mean((30.0 * tau**2) ** 2)), rel=1e-9)
    ls = 30.0 * tau**2 - np.polynomial.polynomial.polyval(tau, line)
    assert fit["d_best_line_residual_rms"] == pytest.approx(np.sqrt(np.mean(ls**2)), rel=1e-6)
    assert fit["d_std"] == pytest.approx(np.std(30.0 * t[(t >= 1.0 - 1e-12) & (t < 3.0 - 1e-12)] ** 2), rel=1e-12)
    with pytest.raises(ConfigError, match="fewer samples than one window"):
        local_polynomial_fit(tr, params, 0.1, [1.0, 1.05])


def test_inertia_drift_terms_account_for_the_bias_of_the_printed_gains() -> None:
    # Why I_hat ends high with the printed Gamma_1: the three rates (information, rectification of the
    # unexplained e_dot ripple, resets integrating I1_hat) must add up to the actual change of I0_hat.
    from lipschitz_ctl.scenarios.megatorque import inertia_drift_terms

    cfg = copy.deepcopy(CFG)
    cfg["sim"]["t_final"] = 8.0
    tr = run_closed_loop(cfg, "adaptive")
    d = inertia_drift_terms(tr, cfg)
    rates = d["restoring"] + d["rectification"] + d["reset"]
    size = abs(d["restoring"]) + abs(d["rectification"]) + abs(d["reset"])
    assert rates * d["duration"] == pytest.approx(d["total_change"], abs=0.01 * size * d["duration"])
    assert d["restoring"] < 0 < d["rectification"] and d["reset"] > 0  # I_hat above I: pulled down, pushed up
    assert d["rectification"] == pytest.approx(d["rectification_edot_sq"], rel=0.2)  # ~ Gamma_1 Gamma <e_dot^2>
    with pytest.raises(ConfigError, match="need an adaptive run"):
        inertia_drift_terms(run_closed_loop(cfg, "ideal"), cfg)
