"""`lipschitz-ctl run megatorque` (the main job) over real ROS 2 nodes: same numbers as offline, figures, bag."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lipschitz_ctl.cli import main
from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.scenarios.megatorque import run_closed_loop, tracking_metrics


@pytest.fixture(scope="module")
def ros_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    import contextlib
    import io

    out = tmp_path_factory.mktemp("mt-ros")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["run", "megatorque", "--mode", "lockstep", "--seconds", "2.5", "--json",
                   "--bag", str(out / "bags"), "--out", str(out / "run")])
    assert rc == 0
    return json.loads(buf.getvalue()), out


def test_adaptive_and_ideal_equal_offline(ros_run: tuple[dict, Path]) -> None:
    metrics, _ = ros_run
    cfg = load_scenario_config("megatorque", overrides=["sim.t_final=2.5"])
    for kind in ("adaptive", "ideal"):
        offline = tracking_metrics(run_closed_loop(cfg, kind), after=2.0)  # type: ignore[arg-type]
        assert metrics[kind]["peak_abs_e1"] == offline["peak_abs_e1"], kind
        assert metrics[kind]["rms_e1"] == offline["rms_e1"], kind


def test_offline_keys_timing_keys_and_bag(ros_run: tuple[dict, Path]) -> None:
    metrics, _ = ros_run
    for key in ("adaptive", "ideal", "I_mean", "I_peak_to_peak", "d_amplitude", "elbow_speed_phase1",
                "elbow_speed_phase2", "estimates_in_box", "rate_hz", "tick_interval_p99_ms", "latency_p50_ms",
                "latency_p99_ms", "latency_max_ms", "missed_ticks", "bag"):
        assert key in metrics, key
    assert metrics["estimates_in_box"] is True
    assert metrics["missed_ticks"] == 0 and metrics["ideal_run"]["missed_ticks"] == 0
    assert metrics["d_amplitude"] is None  # 2.5 s does not reach the 12-16 s window: no number, not a fake one
    bag = Path(metrics["bag"])
    assert (bag / "metadata.yaml").is_file() and any(bag.glob("*.mcap"))
    assert metrics["bag_counts"]["/joint_states"] == round(2.5 / 0.002)


def test_figures_5_9_to_5_15_from_the_ros_run(ros_run: tuple[dict, Path]) -> None:
    _, out = ros_run
    names = sorted(p.name for p in (out / "run").glob("fig5_*.png"))
    assert [n.split("_")[1] for n in names] == sorted(str(i) for i in range(9, 16))
    comparison = json.loads((out / "run" / "comparison.json").read_text())
    row = next(r for r in comparison if r["quantity"].startswith("adaptive peak |e1|"))
    assert row["relation"] == "<" and row["thesis"] == 0.04 and row["satisfied"] is True


def test_flexible_link_over_ros(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    # capfd, not capsys: EventsExecutor enables faulthandler, which needs a real stderr fd
    rc = main(["run", "flexible-link", "--seconds", "6", "--json", "--bag", str(tmp_path / "bags"),
               "--out", str(tmp_path / "run")])
    assert rc == 0
    m = json.loads(capfd.readouterr().out)
    fb = m["output_feedback"]
    assert fb["final_norm_x"] < 1e-3 * 2.0  # from ||x(0)|| = 2 under u = -K x̂ at 500 Hz
    assert fb["final_norm_x_error"] < 1e-3
    assert sorted(p.name for p in (tmp_path / "run").glob("figure_2_*.png")) == ["figure_2_3.png", "figure_2_4.png"]
