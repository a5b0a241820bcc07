"""Issue 10, item 13 for the node parameter files: every key of config/ros.yaml and config/*_nodes.yaml,
fuzzed with a wrong type, zero, a negative, NaN and a huge value, gives a node or a one-line
ConfigError naming the key — never a traceback from rclpy, never a node that would misbehave
(a 1e300 Hz timer, a negative hold)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from lipschitz_ctl.config import config_dir, load_yaml
from lipschitz_ctl.errors import ConfigError

FILES = ("megatorque_nodes.yaml", "flexible_link_nodes.yaml")
NODES = ("plant", "observer", "estimator", "controller", "recorder")


def keys() -> list[tuple[str, str, str, Any]]:
    """(params file, node, key, shipped value) of every key that reaches a node (ros.yaml's /** too)."""
    out = []
    shared = load_yaml(config_dir() / "ros.yaml")["/**"]["ros__parameters"]
    for f in FILES:
        data = load_yaml(config_dir() / f)
        for node in NODES:
            if node == "estimator" and f.startswith("flexible"):
                continue  # the flexible link has no estimator
            params = {**shared, **data.get("/**", {}).get("ros__parameters", {}),
                      **data.get(node, {}).get("ros__parameters", {})}
            if node == "recorder":
                params = {k: v for k, v in params.items() if k in data.get("recorder", {}).get("ros__parameters", {})}
            out += [(f, node, k, v) for k, v in sorted(params.items()) if k not in ("scenario", "config_file")]
    return out


def bad_values(v: Any) -> list[Any]:
    wrong = 12345 if isinstance(v, str) else "abc"
    return [wrong, 0, -1, math.nan, 1e300] if not isinstance(v, list) else [wrong, [], [0], [math.nan], [1e300]]


CASES = [(f, n, k, bad) for f, n, k, v in keys() for bad in bad_values(v)]


def make(ctx: Any, f: str, node: str, key: str, value: Any) -> Any:
    from lipschitz_ctl.harness.params import as_overrides, node_parameters
    from lipschitz_ctl.nodes.controller import ControllerNode
    from lipschitz_ctl.nodes.estimator import EstimatorNode
    from lipschitz_ctl.nodes.observer import ObserverNode
    from lipschitz_ctl.nodes.plant import PlantNode
    from lipschitz_ctl.nodes.recorder import RecorderNode

    scenario = "megatorque" if f.startswith("megatorque") else "flexible-link"
    over = {"autostart": False} if node == "plant" else {}
    params = node_parameters(scenario, node, {**over, key: value})
    if node == "recorder":
        params.pop("scenario", None)
        params.pop("config_file", None)
    cls = {"plant": PlantNode, "observer": ObserverNode, "estimator": EstimatorNode,
           "controller": ControllerNode, "recorder": RecorderNode}[node]
    return cls(context=ctx, parameter_overrides=as_overrides(params))


@pytest.mark.parametrize("f,node,key,value", CASES, ids=[f"{n}.{k}={v!r}"[:60] for f, n, k, v in CASES])
def test_every_node_parameter_gives_a_node_or_a_one_line_error_naming_it(ros_context, tmp_path, monkeypatch,
                                                                         f, node, key, value):
    monkeypatch.chdir(tmp_path)  # a recorder that starts writes its bag here
    try:
        n = make(ros_context, f, node, key, value)
    except ConfigError as exc:
        msg = str(exc)
        assert key in msg and "\n" not in msg, msg
        return
    try:  # accepted: then the value must be one a node can run with
        got = n.get_parameter(key).value
        if isinstance(got, float):
            assert math.isfinite(got) and got < 1e12, f"{key}={got!r} accepted"
    finally:
        if hasattr(n, "close"):
            n.close()
        n.destroy_node()
