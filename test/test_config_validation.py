"""Configuration validated once, at load: one-line errors naming the key, the memory budget, overrides."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tracemalloc
import warnings
from pathlib import Path
from typing import Annotated

import pytest
import yaml

from lipschitz_ctl.cli import main
from lipschitz_ctl.config import apply_overrides, load_scenario_config, parse_yaml
from lipschitz_ctl.config_schemas import check_run_length, schema_for, validate_scenario_config
from lipschitz_ctl.config_schemas.base import MEMORY_BUDGET_ENV, memory_budget
from lipschitz_ctl.config_schemas.fields import integer, number, reason, vector
from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.scenarios import all_scenarios


def _cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``lipschitz-ctl ARGS`` as a new process, as a user runs it (bounded by a timeout)."""
    return subprocess.run([sys.executable, "-m", "lipschitz_ctl.cli", *args], capture_output=True, text=True,
                          timeout=120, env={**os.environ, **(env or {})}, check=False)


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("observer.eta=abc", "observer.eta must be a finite number > 0"),
        ("sim.dt=0", "sim.dt must be a finite number > 0"),
        ("sim.t_final=1e9", "sim.t_final = 1e+09, sim.dt = 0.001 makes the run keep 1e+12 samples"),
    ],
)
def test_the_issue_s_three_commands_exit_2_with_one_line_naming_the_key(
    tmp_path: Path, override: str, expected: str
) -> None:
    proc = _cli("simulate", "flexible-link", "--out", str(tmp_path), "--set", override)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("lipschitz-ctl: error: flexible-link configuration: ")
    assert expected in lines[0]
    assert not any(tmp_path.iterdir()), "nothing may be simulated or written"


def test_the_memory_error_states_need_and_budget() -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario_config("flexible-link", overrides=["sim.t_final=1e9"])
    msg = str(info.value)
    assert "TiB" in msg and "over the memory budget of 2.0 GiB" in msg and MEMORY_BUDGET_ENV in msg


def test_the_budget_comes_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    # 10 s at 1 kHz, two runs at ~350 B per sample: 3.5 MB, over a 1-MiB budget, within 16 MiB.
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "1")
    assert memory_budget() == 1024**2
    with pytest.raises(ConfigError, match=r"sim\.t_final = 10.*over the memory budget of 1\.0 MiB"):
        load_scenario_config("flexible-link")
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "16")
    load_scenario_config("flexible-link")
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "lots")
    with pytest.raises(ConfigError, match=f"{MEMORY_BUDGET_ENV} must be a number of MiB > 0, got 'lots'"):
        load_scenario_config("flexible-link")


@pytest.mark.parametrize(
    ("seconds", "expected"),
    [
        ("nan", "--seconds must be a finite number of seconds > 0, got nan"),
        ("-1", "--seconds must be a finite number of seconds > 0, got -1.0"),
        ("1e9", "--seconds = 1e+09, drive.control_period = 0.002 makes the run keep 5e+11 samples"),
    ],
)
def test_run_seconds_is_checked_before_any_ros_import(capsys: pytest.CaptureFixture[str], seconds: str,
                                                      expected: str) -> None:
    assert main(["run", "megatorque", "--seconds", seconds]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err, err


def test_run_length_within_the_budget_passes() -> None:
    check_run_length("megatorque", load_scenario_config("megatorque"), 30.0)
    check_run_length("flexible-link", load_scenario_config("flexible-link"), 10.0)


def test_a_design_condition_broken_by_an_override_names_the_override(capsys: pytest.CaptureFixture[str]) -> None:
    # observer.eta = 5 is a valid number but breaks (2.48): gamma'^2 + eta < delta^2 = 0.70.
    assert main(["design", "flexible-link", "--set", "observer.eta=5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "(2.48)" in err and err.rstrip().endswith("[with --set observer.eta=5]"), err


def test_a_config_file_with_a_typo_or_a_missing_key_is_refused(tmp_path: Path) -> None:
    cfg = load_scenario_config("flexible-link")
    cfg["observer"]["etaa"] = cfg["observer"].pop("eta")
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError) as info:
        load_scenario_config("flexible-link", config_file=path)
    msg = str(info.value)
    assert str(path) in msg and "observer.eta is required but missing" in msg
    assert "observer.etaa is not a known key here" in msg and "\n" not in msg


def test_several_errors_share_one_line() -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario_config("megatorque", overrides=["arm.p1=x", "adaptive.Kv=-1", "sim.x0=[1, 2]",
                                                      "ideal.xi=0", "elbow.torques=[]"])
    msg = str(info.value)
    assert "\n" not in msg and msg.count(";") == 2 and msg.endswith("(and 2 more)")
    assert msg.startswith("megatorque configuration: arm.p1 must be a finite number > 0, got 'x'; ")


def test_cross_field_constraints_name_the_keys() -> None:
    cases = [
        ("flexible-link", ["observer.L1=[[1, 2, 3], [1, 2, 3], [1, 2, 3], [1, 2, 3]]"], "observer.L1 must be 4x2"),
        ("flexible-link", ["sim.dt=0.5", "sim.t_final=0.1"], "sim.t_final must be >= sim.dt = 0.5"),
        ("example-5-1", ["estimator.rho1=3000"], "estimator.rho1 must be < estimator.rho0 = 2400"),
        ("example-5-1", ["cases[2].theta2=1.5"], "cases[2].theta2 must lie in (-"),
        ("example-5-1", ["case=7"], "case must be one of the parameter sets in cases: [1, 2, 3, 4, 5]"),
        ("megatorque", ["estimator.window=0.101"], "estimator.window must be a whole number (>= 1) of drive"),
        ("megatorque", ["elbow.switch_times=[]"], "elbow.switch_times must hold len(elbow.torques) - 1 = 1"),
        ("megatorque", ["estimator.theta0[0]=20"], "estimator.theta0[0] must lie inside (estimator.lower[0]"),
        ("megatorque", ["arm.fc2=1e4"], "arm.fv2 with arm.fc2, arm.sign_smoothing gives a friction rate"),
        ("megatorque", ["identification.gamma=2000"], "identification.gamma must be < 2 / drive.control_period"),
        ("large-scale-diverging", ["are.prefeedback.observer_poles[1]=[-1, -2]"],
         "are.prefeedback.observer_poles[1] must hold n_2 = 3 poles"),
        ("large-scale-are", ["design.tunings=[{eta: 0.1, eta_tilde: 0.5, eps: 0.5}]"],
         "design.tunings must list 2 tunings"),
        ("lugre-link", ["model.F_s=1"], "model.F_s must be >= model.F_c = 1.557"),
        ("lugre-link", ["sim.transient=25"], "sim.transient must be < sim.t_final"),
        ("example-4-2", ["design.keep=['1*z3']"], "design.keep[0] must name a component of the modified form"),
        ("example-4-2", ["design.P_z=[[-1.0, 0.0], [0.0, 1.0]]"], "design.P_z must be positive definite (A4.5"),
        ("example-4-1", ["system.sample_high=[3.0, -4.0]"], "system.sample_high[1] must be > system.sample_low[1]"),
    ]
    for name, overrides, expected in cases:
        with pytest.raises(ConfigError) as info:
            load_scenario_config(name, overrides=overrides)
        assert expected in str(info.value), (name, overrides, str(info.value))


def test_every_shipped_configuration_is_valid_and_returned_unchanged() -> None:
    for name in all_scenarios():
        raw = yaml.safe_load((Path(__file__).parents[1] / "config" / f"{name}.yaml").read_text())
        cfg = load_scenario_config(name)
        if name == "large-scale-diverging":  # YAML 1.1 read "1.0e6" as a string; YAML 1.2 as the number
            assert raw["sim"]["blowup"] == "1.0e6" and cfg["sim"]["blowup"] == 1.0e6
            raw["sim"]["blowup"] = 1.0e6
        assert cfg == raw, name


def test_yaml_reads_exponent_floats_as_numbers() -> None:
    assert parse_yaml("[1e9, 1.0e6, -2E-3, .5e3, 12, 1.5, abc, 1e]") == [1e9, 1e6, -2e-3, 500.0, 12, 1.5, "abc", "1e"]


def test_overrides_address_list_entries_and_integer_keys() -> None:
    cfg = load_scenario_config("large-scale-are", overrides=["design.tunings[1].eta=0.02"])
    assert cfg["design"]["tunings"][1]["eta"] == 0.02
    cfg = load_scenario_config("example-5-1", overrides=["cases.3.theta2=0.25", "estimator.orders.0=4"])
    assert cfg["cases"][3]["theta2"] == 0.25 and cfg["estimator"]["orders"] == [4, 1]
    with pytest.raises(ConfigError, match=r"'design\.tunings\.2' is not an index of a list of 2"):
        apply_overrides(load_scenario_config("large-scale-are"), ["design.tunings[2].eta=1"])
    with pytest.raises(ConfigError, match=r"'sim\.dt' holds a value, not keys"):
        apply_overrides(load_scenario_config("flexible-link"), ["sim.dt.x=1"])


def test_validation_returns_plain_data_and_is_idempotent() -> None:
    cfg = load_scenario_config("megatorque")
    assert validate_scenario_config("megatorque", cfg) == cfg
    with pytest.raises(ConfigError, match="no configuration schema for scenario 'no-such'"):
        validate_scenario_config("no-such", {})


def test_the_checks_validate_a_single_value_for_node_parameters() -> None:
    rate = reason(Annotated[float, number(ge=0)])
    assert rate(500.0) is None and rate(0) is None
    assert rate(-1.0) == "must be a finite number >= 0, got -1.0"
    assert rate(math.inf) == "must be a finite number >= 0, got inf"
    assert rate(True) == "must be a finite number >= 0, got True"
    depth = reason(Annotated[int, integer(ge=1, le=1000)])
    assert depth(20) is None and depth(2.5) == "must be an integer >= 1 and <= 1000, got 2.5"
    limits = reason(Annotated[list[float], vector(size=2, gt=0)])
    assert limits([240.0, 40.0]) is None
    assert limits([240.0, -40.0]) == "element [1] must be a finite number > 0, got -40.0"


#: Horizons (two lengths) and overrides that make each scenario's recorded arrays dominate its memory peak.
MEMORY_RUNS: dict[str, tuple[float, float, tuple[str, ...]]] = {
    "flexible-link": (0.25, 0.75, ()),
    "example-4-2": (1.0, 3.0, ("sim.record_every=1",)),
    "lugre-link": (0.5, 1.5, ("sim.record_every=1", "sim.transient=0.1", "noise.enabled=false",
                              "sim.baseline_without_adaptation=false")),
    "large-scale-are": (0.25, 0.75, ("sim.record_every=1",)),  # the -lmi/-diverging loops are the same code
    "example-5-1": (0.5, 1.5, ("sim.skip=0.1",)),
    "megatorque": (0.5, 1.5, ("sim.compare_no_adaptation=false",)),
}


@pytest.mark.parametrize("name", sorted(MEMORY_RUNS))
def test_the_memory_estimate_bounds_what_a_run_keeps(name: str) -> None:
    """The schema's estimate of the recorded arrays grows at least as fast as the traced peak, and < 4x."""
    t1, t2, extra = MEMORY_RUNS[name]
    scenario = all_scenarios()[name]
    grown: list[float] = []
    estimated: list[float] = []
    for t_final in (t1, t2):
        cfg = load_scenario_config(name, overrides=[*extra, f"sim.t_final={t_final}"])
        estimated.append(sum(b.bytes for b in schema_for(name).model_validate(cfg).buffers()))
        assert scenario.simulate is not None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scenario.simulate(cfg, None)  # imports and caches outside the measurement
            tracemalloc.start()
            try:
                scenario.simulate(cfg, None)
                grown.append(tracemalloc.get_traced_memory()[1])
            finally:
                tracemalloc.stop()
    measured = grown[1] - grown[0]
    estimate = estimated[1] - estimated[0]
    assert measured > 50_000, f"{name}: the horizons are too short to measure ({measured} B)"
    assert measured <= estimate < 4 * measured, f"{name}: estimate {estimate} B vs traced {measured} B"


def test_every_scenario_with_a_horizon_declares_its_buffers() -> None:
    for name, scenario in all_scenarios().items():
        model = schema_for(name).model_validate(load_scenario_config(name))
        if scenario.simulate is not None:
            assert model.buffers(), f"{name} simulates but declares no buffers"
            assert schema_for(name).short_run, f"{name} declares no short run for the fuzz test"
