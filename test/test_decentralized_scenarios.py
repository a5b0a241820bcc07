"""Chapter 3 scenarios through the CLI: design JSON keys, figures, metrics, and the diverging case."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.cli import main


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_design_are_json(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, ["design", "large-scale-are", "--json"])
    for key in ("gamma", "P1", "Pt1", "P2", "Pt2", "K1", "K2", "L1", "L2", "conditions"):
        assert key in d
    assert d["gamma"] == pytest.approx(0.4, abs=1e-12)
    np.testing.assert_allclose(d["L2"], [[0.33579], [-0.2157], [0.1625]], atol=1e-5)
    np.testing.assert_allclose(d["L1_used"], 100 * np.asarray(d["L1"]), rtol=1e-12)  # 100 L_1 (Sec. 3.4.2)
    assert all(c["satisfied"] for c in d["conditions"] if c["name"] in ("(3.64)", "(3.71)"))
    assert d["certificate_3_21"]["alpha_max"] >= 0.2


def test_design_are_failing_condition_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "large-scale-are", "--json", "--set", "plant.alpha=[0.3, 0.3]"]) == 2
    assert "(3.64) violated: subsystem 2" in capsys.readouterr().err


def test_design_lmi_json(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, ["design", "large-scale-lmi", "--json"])
    for key in ("K_D", "L_D", "gamma_i", "beta_i", "alpha_certified", "status"):
        assert key in d
    assert d["status"] == "optimal"
    assert d["alpha_certified"] >= 0.2 and d["certified_at_alpha"]
    assert np.asarray(d["K_D"]).shape == (2, 5) and np.asarray(d["L_D"]).shape == (5, 2)
    assert d["margins"]["max_eig_closed_loop_3_21"] < 0
    assert d["printed_gains_certified_at_alpha"]


@pytest.mark.parametrize(
    ("name", "figures"),
    [
        ("large-scale-are", ("figure_3_3.png", "figure_3_4.png")),
        ("large-scale-lmi", ("figure_3_1.png", "figure_3_2.png")),
    ],
)
def test_simulate_example_3_1(name: str, figures: tuple[str, str], tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / name
    argv = ["simulate", name, "--out", str(out), "--set", "sim.t_final=6", "--set", "sim.dt=0.002"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "ours vs thesis" in printed
    for fig in figures:
        assert (out / fig).stat().st_size > 10_000
    metrics = json.loads((out / "metrics.json").read_text())
    cl = metrics["closed_loop"]
    assert cl["converged"] and cl["final_norm_x"] < 0.05 * cl["norm_x0"]
    assert cl["final_norm_error"] < 0.05 * cl["norm_x0"]
    rows = json.loads((out / "comparison.json").read_text())
    assert len(rows) > 5 and all("thesis" in r for r in rows)


def test_diverging_case_open_loop_diverges_design_converges(tmp_path: Path) -> None:
    out = tmp_path / "div"
    argv = ["simulate", "large-scale-diverging", "--out", str(out), "--set", "sim.t_final=30",
            "--set", "sim.dt=0.01", "--set", "lmi.margin_sweep=[0.5]"]
    assert main(argv) == 0
    m = json.loads((out / "metrics.json").read_text())
    design = m["design"]
    alpha = max(design["alpha"])
    ol = design["open_loop"]
    # The open loop is unstable at the origin beyond a small α, and certified (3.21) only below it.
    assert ol["alpha_certified_3_21"] < ol["alpha_linear_threshold"] < alpha
    assert ol["spectral_abscissa_at_alpha"] > 0
    # The LMI design certifies the scenario's α (Remark 3.5) and the gains pass (3.21) there too.
    assert design["lmi"]["status"] == "optimal"
    assert design["lmi"]["alpha_certified"] >= alpha and design["lmi"]["certified_at_alpha"]
    assert design["lmi"]["certificate_3_21_alpha_max"] >= alpha
    # The ARE route's conditions are too conservative for any diverging case here.
    assert not design["are"]["certifies_a_diverging_case"]
    assert design["are"]["largest_alpha_prefeedback"] < ol["alpha_linear_threshold"]
    # Simulation: open loop grows, designed loop converges.
    assert m["open_loop"]["final_norm_x"] > 3 * m["open_loop"]["norm_x0"]
    assert m["closed_loop_lmi"]["converged"]
    assert (out / "diverging_open_vs_designed.png").stat().st_size > 10_000
