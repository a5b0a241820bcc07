"""User systems from YAML (lipschitz_ctl.design.user_system) and the CLI around them."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from lipschitz_ctl.cli import main
from lipschitz_ctl.design.user_system import load_system, parse_system
from lipschitz_ctl.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "config" / "systems" / "flexible_link.yaml"


def _base() -> dict[str, Any]:
    return yaml.safe_load(EXAMPLE.read_text())


def test_example_file_gives_example_2_1_bounds() -> None:
    s = load_system(EXAMPLE)
    assert s.A.shape == (4, 4) and s.states[2] == "theta_l"
    lo, hi = s.bounds.jacobian_lower, s.bounds.jacobian_upper
    assert lo is not None and hi is not None
    # ∂(−3.33 sin θ_l)/∂θ_l = −3.33 cos θ_l on |θ_l| ≤ 10 ⊂ [−3.33, 3.33] (interval enclosure, outward rounded)
    assert lo[3, 2] <= -3.33 and hi[3, 2] >= 3.33 and hi[3, 2] == pytest.approx(3.33, rel=1e-12)
    assert s.bounds.entries == ((3, 2),)
    assert s.phi(np.array([0, 0, 1.0, 0]))[3] == pytest.approx(-3.33 * np.sin(1.0))


def test_interval_bounds_enclose_sampled_jacobian() -> None:
    d = _base()
    d["phi"] = ["0", "x2*x3", "0", "-sin(x1)*cos(x3)"]
    d.pop("states")
    d["box"] = {"lower": [-1, -2, -0.5, -1], "upper": [1, 2, 0.5, 1]}
    s = parse_system(d)
    lo, hi = s.bounds.jacobian_lower, s.bounds.jacobian_upper
    assert lo is not None and hi is not None
    rng = np.random.default_rng(7)
    for x in rng.uniform(d["box"]["lower"], d["box"]["upper"], size=(500, 4)):
        J = np.zeros((4, 4))
        J[1, 1], J[1, 2] = x[2], x[1]
        J[3, 0], J[3, 2] = -np.cos(x[0]) * np.cos(x[2]), np.sin(x[0]) * np.sin(x[2])
        assert np.all(J >= lo - 1e-12) and np.all(J <= hi + 1e-12)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(A=[[0, 1], [2, "a"]]), r"A\[1\]\[1\] = 'a' is not a number"),
        (lambda d: d.update(B=[[1.0], [0.0]]), r"B must have 4 rows \(n = 4\), got shape \(2, 1\)"),
        (lambda d: d.update(C=[[1.0, 0.0]]), r"C must have 4 columns"),
        (lambda d: d.update(phi=["0", "0", "0", "-sin(q7)"]), r"unknown symbol\(s\) \['q7'\]"),
        (lambda d: d.update(phi=["0", "0", "0"]), "phi must be a list of n = 4 expressions"),
        (lambda d: d.update(phi=["0", "0", "0", "cos(theta_l)"]), r"Φ\(0\) must be 0"),
        (lambda d: d.update(B=[[0.0], [0.0], [0.0], [1.0]], A=np.diag([-1.0, -2, -3, -4]).tolist()),
         r"A2.3 \(\(A, B\) controllable\) violated: controllability matrix has rank 1 < n = 4"),
        (lambda d: d.update(C=[[0.0, 0.0, 1.0, 0.0]], A=np.diag([-1.0, -2, -3, -4]).tolist(),
                            B=[[1.0], [1.0], [1.0], [1.0]]),
         r"A2.5 \(\(C, A\) observable\) violated"),
        (lambda d: d.pop("box"), "a phi expression needs a box"),
        (lambda d: (d.pop("phi")), "give phi"),
    ],
)
def test_bad_files_give_one_line_errors(change: Any, message: str) -> None:
    d = _base()
    change(d)
    with pytest.raises(ConfigError, match=message):
        parse_system(d)


def test_declared_bounds_without_expression() -> None:
    d = _base()
    d.pop("phi")
    d["bounds"] = {"lipschitz": 0.5}
    s = parse_system(d)
    assert s.bounds.available_methods() == ("lipschitz", "one-sided")
    assert s.bounds.lipschitz_constant() == 0.5


def test_cli_error_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = _base()
    d["phi"] = ["0", "0", "0", "-sin(zz)"]
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    assert main(["design", "--system", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "unknown symbol(s) ['zz']" in err


def test_design_and_certify_a_user_system_from_the_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "--system", str(EXAMPLE), "--method", "structured", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    d = out["designs"][0]
    assert d["observer"]["certified"] and d["state_feedback"]["certified"]
    assert d["state_feedback"]["gain_norm"] <= 10 * 9.1157 * (1 + 1e-7)
    assert main(["certify", "--system", str(EXAMPLE), "--methods", "structured", "--quick", "--gain-bound", "1",
                 "--t-final", "6", "--out", str(tmp_path), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    row = res["methods"][0]
    # nominal scale 1 = Φ as written (γ = 3.33): certified continuous and at 1 ms with room to spare
    assert row["output_feedback"]["gamma_cont"] > 1.0
    assert row["output_feedback"]["best_sampled_within_bound"]["gamma"] > 1.0
    sims = {s["multiple_of_certified"]: s for s in res["simulations"]}
    assert sims[1.0]["converged"], sims[1.0]
    assert (tmp_path / "gamma_vs_gain_bound.png").is_file() and (tmp_path / "certify.json").is_file()
