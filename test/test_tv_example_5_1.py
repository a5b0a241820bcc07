"""Example 5.1 end to end through the CLI (shortened horizons; the full 20 s runs are the scenario's)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.cli import main
from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.models.example_5_1 import Example51Case, simulate_example_5_1
from lipschitz_ctl.scenarios.example_5_1 import run_case


def _simulate(case: int, tmp_path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> dict:
    out = tmp_path / f"case{case}"
    rc = main(["simulate", "example-5-1", "--case", str(case), "--out", str(out), "--json", *extra])
    assert rc == 0
    metrics = json.loads(capsys.readouterr().out)
    assert (out / f"fig5_{3 + case}_example_5_1_set{case}.png").stat().st_size > 10_000
    assert json.loads((out / "metrics.json").read_text())["case"] == case
    return metrics


def test_noise_free_gradient_beats_least_squares(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    m = _simulate(2, tmp_path, capsys, "--set", "sim.t_final=6")
    ls, gr = m["rms_error"]["ls"], m["rms_error"]["gradient"]
    assert len(ls) == 2 and len(gr) == 2
    # both track theta1* = sin(pi t) (RMS well below the signal's 0.71) and theta2* = 0.5
    assert ls[0] < 0.4 and gr[0] < 0.4 and ls[1] < 0.2 and gr[1] < 0.2
    assert gr[0] < ls[0]  # thesis: gradient better without noise
    assert m["max_reset_jump"]["ls"] < 1e-12 and m["max_reset_jump"]["gradient"] < 1e-12
    assert m["window_resets"] == 59


def test_with_noise_least_squares_is_smoother(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    m = _simulate(4, tmp_path, capsys, "--set", "sim.t_final=6")
    assert m["rms_rate"]["ls"][0] < 0.8 * m["rms_rate"]["gradient"][0]
    assert m["rms_rate"]["ls"][1] < 0.8 * m["rms_rate"]["gradient"][1]
    assert m["rms_error"]["ls"][0] < 0.6 and m["rms_error"]["gradient"][0] < 0.6


def test_plant_regression_is_exact_and_noise_as_configured() -> None:
    case = Example51Case(5, ((1.0, 1.0), (1.0, 0.2)), 0.5, 0.01)
    d = simulate_example_5_1(case, t_final=5.0, dt=1e-3, rng=np.random.default_rng(3))
    np.testing.assert_allclose(d["z"], np.sum(d["theta_star"] * d["phi"], axis=1) + d["noise"], atol=1e-14)
    assert np.var(d["noise"]) == pytest.approx(0.01, rel=0.1)
    assert np.var(d["u"]) == pytest.approx(0.01, rel=0.2)
    np.testing.assert_allclose(d["theta_star"][:, 0], np.sin(np.pi * d["t"]) + np.sin(np.pi * d["t"] / 5))


def test_unknown_case_is_reported() -> None:
    # refused at load by the schema, before anything runs
    with pytest.raises(ConfigError, match=r"case must be one of the parameter sets in cases: \[1, 2, 3, 4, 5\], got 7"):
        load_scenario_config("example-5-1", overrides=["case=7"])
    cfg = load_scenario_config("example-5-1")
    cfg["case"] = 7  # a mapping that bypassed the loader: the scenario still refuses it
    with pytest.raises(ConfigError, match=r"case 7 is not in Table 5.1; known sets: \[1, 2, 3, 4, 5\]"):
        run_case(cfg)
