"""CLI behaviour: overrides, config replacement, one-line errors with exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from lipschitz_ctl.cli import main
from lipschitz_ctl.config import apply_overrides, load_scenario_config, parse_override
from lipschitz_ctl.errors import ConfigError


def test_set_override_changes_the_design(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "flexible-link", "--json"]) == 0
    base = json.loads(capsys.readouterr().out)
    assert main(["design", "flexible-link", "--json", "--set", "controller.eta=0.001"]) == 0
    other = json.loads(capsys.readouterr().out)
    assert other["delta_c"] != base["delta_c"]


def test_config_file_replaces_the_shipped_one(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = load_scenario_config("flexible-link")
    cfg["observer"]["eta"] = 0.2
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert main(["design", "flexible-link", "--json", "--config", str(path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["conditions"]["(2.48)"]["lhs"] == pytest.approx(0.333**2 + 0.2)


def test_unknown_scenario_is_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "no-such-example"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown scenario 'no-such-example'" in err and "flexible-link" in err


def test_infeasible_design_is_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "flexible-link", "--set", "observer.gamma_prime=3.33"]) == 2
    err = capsys.readouterr().err
    assert "(2.48) violated" in err and "Traceback" not in err


def test_unknown_override_key(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "flexible-link", "--set", "observer.etta=1"]) == 2
    assert "no key 'observer.etta'" in capsys.readouterr().err


def test_parse_override_values() -> None:
    assert parse_override("a.b=[1, 2]") == (["a", "b"], [1, 2])
    assert parse_override("x=0.5") == (["x"], 0.5)
    with pytest.raises(ConfigError, match=r"dotted\.key=value"):
        parse_override("novalue")
    with pytest.raises(ConfigError, match="empty key"):
        parse_override("a..b=1")
    assert apply_overrides({"a": {"b": 1}}, ["a.b=2"]) == {"a": {"b": 2}}


def test_list_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list", "--json"]) == 0
    names = {row["name"] for row in json.loads(capsys.readouterr().out)}
    assert "flexible-link" in names


def test_missing_bag_is_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(tmp_path / "no-bag")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bag not found" in err


def test_infeasible_lmi_design_is_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "large-scale-lmi", "--set", "lmi.margin=1000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "solver status" in err and "Traceback" not in err


@pytest.mark.parametrize("command", ["list", "design", "simulate", "run", "replay", "report", "bench", "bag"])
def test_every_subcommand_has_help_with_examples(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as ei:
        main([command, "--help"])
    assert ei.value.code == 0
    assert "example" in capsys.readouterr().out
