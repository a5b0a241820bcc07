"""Replay of a bag recorded with the estimator's identification method reproduces the live estimates."""

from __future__ import annotations

from pathlib import Path

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.harness import Loop, LoopOptions
from lipschitz_ctl.replay import replay_offline


def test_replay_with_the_recorded_method_is_identical(tmp_path: Path) -> None:
    seconds = 1.0
    cfg = load_scenario_config("megatorque", overrides=[f"sim.t_final={seconds}"])
    opts = LoopOptions(mode="lockstep", seconds=seconds, bag_dir=tmp_path, bag_name="ident-gradient",
                       node_overrides={"estimator": {"method": "gradient"}})
    with Loop("megatorque", cfg, opts) as loop:
        loop.run()
        bag = loop.bag
        loop.nodes["recorder"].close()
    assert bag is not None
    same = replay_offline(bag, method="gradient")
    assert same["samples"] == round(seconds / 0.002)
    assert same["estimate_vs_live"]["matched"] == same["samples"]
    assert same["estimate_vs_live"]["identical"] is True
    other = replay_offline(bag)  # the default (adaptive) estimator is a different law
    assert other["estimate_vs_live"]["identical"] is False
    assert other["estimate_vs_live"]["max_abs_diff"] > 1e-3
