"""Example 2.1 simulations: convergence under u = −Kx̂ vs u = 0, and the runtime classes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.cli import main
from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import ValidationError
from lipschitz_ctl.scenarios.flexible_link import build_design, make_controller, simulate_loop, trajectory_metrics


@pytest.fixture(scope="module")
def metrics(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("fl")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["simulate", "flexible-link", "--out", str(out), "--json"])
    assert rc == 0
    data = json.loads(buf.getvalue())
    data["_out"] = str(out)
    return data


def test_output_feedback_converges_much_faster(metrics: dict) -> None:
    fb, ol = metrics["output_feedback"], metrics["observer_only"]
    assert fb["final_norm_x"] < 1e-6
    assert ol["final_norm_x"] > 1e3 * fb["final_norm_x"]
    assert fb["t_settle_x"] is not None and fb["t_settle_x"] < 5.0
    assert ol["t_settle_x"] is None or ol["t_settle_x"] > 2 * fb["t_settle_x"]


def test_estimation_error_converges_in_both(metrics: dict) -> None:
    x0_norm = 2.0  # ||x(0) − x̂(0)|| = ||[1,1,1,1]||
    for run in ("observer_only", "output_feedback"):
        assert metrics[run]["final_norm_x_error"] < 1e-6 * x0_norm


def test_figures_and_metrics_written(metrics: dict) -> None:
    out = Path(metrics["_out"])
    for i in range(1, 5):
        png = out / f"figure_2_{i}.png"
        assert png.stat().st_size > 10_000
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk["output_feedback"]["final_norm_x"] == metrics["output_feedback"]["final_norm_x"]


def test_error_decays_exponentially_along_the_run() -> None:
    """Theorem 2.3: ||x − x̂|| decreases by orders of magnitude every few seconds (u = 0)."""
    cfg = load_scenario_config("flexible-link", overrides=["sim.t_final=6.0", "sim.dt=0.002"])
    d = build_design(cfg)
    ctl = make_controller(d, np.zeros(4))
    tr = simulate_loop(d.model, ctl, x0=np.ones(4), t_final=6.0, dt=0.002, plant_substeps=1, closed_loop=False)
    e = np.linalg.norm(tr.x - tr.x_hat, axis=1)
    idx = [round(s / 0.002) for s in (0.0, 2.0, 4.0, 6.0)]
    assert e[idx[1]] < 0.1 * e[idx[0]] and e[idx[2]] < 0.1 * e[idx[1]] and e[idx[3]] < 0.1 * e[idx[2]]
    m = trajectory_metrics(tr, 0.01)
    assert m["final_norm_x_error"] == pytest.approx(e[-1])


def test_sampled_loop_error_floor_scales_with_period() -> None:
    """The ZOH loop (what the 500 Hz nodes run) keeps an O(dt) estimation error while the plant moves."""
    cfg = load_scenario_config("flexible-link")
    d = build_design(cfg)
    floors = []
    for dt in (0.004, 0.002):
        tr = simulate_loop(d.model, make_controller(d, np.zeros(4)), x0=np.ones(4), t_final=6.0, dt=dt,
                           plant_substeps=2, closed_loop=False, sampled=True)
        e = np.linalg.norm(tr.x - tr.x_hat, axis=1)
        floors.append(float(np.max(e[tr.t >= 4.0])))
    assert floors[1] == pytest.approx(floors[0] / 2, rel=0.2)
    assert floors[1] < 1e-2


def test_observer_rejects_bad_measurement_without_state_change() -> None:
    cfg = load_scenario_config("flexible-link")
    ctl = make_controller(build_design(cfg), np.zeros(4))
    ctl.step(0.0, 0.001, np.array([1.0, 0.5]))
    before = ctl.x_hat.copy()
    with pytest.raises(ValidationError, match="non-finite"):
        ctl.step(0.001, 0.001, np.array([np.nan, 0.0]))
    with pytest.raises(ValidationError, match="length 2"):
        ctl.step(0.001, 0.001, np.array([1.0, 0.0, 0.0]))
    with pytest.raises(ValidationError, match="time went backwards"):
        ctl.observer.step(-1.0, 0.001, np.zeros(2), np.zeros(1))
    assert np.array_equal(ctl.x_hat, before)


def test_design_json_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "flexible-link", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("delta_o", "delta_c", "P_o", "L_prime", "L", "P_c", "K_prime", "K"):
        assert key in data
    assert np.asarray(data["P_o"]).shape == (4, 4) and np.asarray(data["K"]).shape == (1, 4)
