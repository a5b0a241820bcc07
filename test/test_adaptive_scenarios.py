"""Chapter 4 scenarios through the CLI: the --json keys the checks rely on, figures, errors."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.cli import main

REPO = Path(__file__).resolve().parents[1]


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_design_example_4_1_json_through_the_console_script():
    exe = Path(sys.executable).with_name("lipschitz-ctl")
    out = subprocess.run([str(exe), "design", "example-4-1", "--json"], capture_output=True, text=True,
                         check=True, cwd=REPO, timeout=60)
    cases = json.loads(out.stdout)
    assert isinstance(cases, list)
    assert [(c["case"], c["q"]) for c in cases] == [("general", 8), ("f_z = 0", 6), ("g_z12 = 0", 7)]
    assert all(c["q"] == c["q_thesis"] for c in cases)
    assert cases[2]["Z"][:2] == ["z1", "z1"] and cases[2]["Theta"][:2] == ["theta1", "theta2"]


def test_simulate_example_4_2_json(capsys, tmp_path):
    m = _json(capsys, ["simulate", "example-4-2", "--json", "--out", str(tmp_path), "--set", "sim.t_final=10"])
    assert m["final_norm_x"] < 1e-3
    assert m["final_norm_Z_error"] < 1e-3 < m["initial_norm_Z_error"]
    assert 0.0 < m["max_abs_theta_hat"] < 10.0
    assert m["max_V_increase"] <= 1e-9 * m["V_initial"]
    assert m["q"] == 5
    for name in ("fig4_2_x.png", "fig4_3_Z.png", "fig4_4_theta.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert json.loads((tmp_path / "metrics.json").read_text())["q"] == 5
    rows = json.loads((tmp_path / "comparison.json").read_text())
    assert any(r["quantity"].startswith("q ") and r["ours"] == r["thesis"] == 5 for r in rows)


def test_simulate_lugre_link_json(capsys, tmp_path):
    m = _json(capsys, ["simulate", "lugre-link", "--json", "--out", str(tmp_path),
                       "--set", "sim.t_final=4", "--set", "noise.enabled=false"])
    # Tracking error decays well below the 1 rad amplitude; Ẑ follows z (error a fraction of |z|).
    assert m["rms_e1_after_transient"] < 1e-3 < m["max_abs_e1"]
    assert m["rms_z_error_after_transient"] < 0.3 * m["rms_z_after_transient"]
    assert m["max_abs_P_minus_thesis"] < 1e-9
    assert (m["q"], m["q_z"]) == (3, 2)
    # the Θ̂-frozen baseline runs too (same feedback + feedforward) and also tracks
    assert 0.0 < m["baseline_rms_e1_after_transient"] < 1e-3
    for name in ("fig4_6_tracking.png", "fig4_7_z.png", "fig4_8_theta.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_design_lugre_reports_the_printed_p(capsys):
    d = _json(capsys, ["design", "lugre-link", "--json"])
    assert d["max_abs_P_minus_thesis"] < 1e-9
    assert np.allclose(d["Q_implied_by_printed_c_P"], 50.0 * np.eye(2), rtol=0.0, atol=1e-9)
    assert d["Z_estimated"] == ["theta1*z1", "theta2*z1"]


@pytest.mark.parametrize(
    ("scenario", "override", "pattern"),
    [
        ("lugre-link", "design.c=[-1.0, 2.0]", r"design\.c\[0\] must be > 0 \(\(4.39\): M - h cᵀ must be Hurwitz"),
        ("example-4-2", "design.P_z=[[-1.0, 0.0], [0.0, 1.0]]", r"design\.P_z must be positive definite \(A4.5"),
        ("example-4-2", "design.theta_sign=[0.0, 1.0]", r"design\.theta_sign\[0\] must be 1 or -1 .*A4.6"),
    ],
)
def test_bad_configuration_exits_2_with_the_condition(capsys, scenario, override, pattern):
    assert main(["design", scenario, "--set", override]) == 2
    assert re.search(pattern, capsys.readouterr().err)
