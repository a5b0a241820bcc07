"""Node parameter files (``<node>: ros__parameters:``) as rclpy parameter overrides."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..config import config_dir, load_yaml
from ..errors import ConfigError
from ..runtime.registry import get_runtime

SHARED_PARAM_FILE = "ros.yaml"


def node_params_file(scenario: str) -> Path:
    """The scenario runtime's node-parameter file in ``config/`` (``ScenarioRuntime.node_params_file``)."""
    return config_dir() / get_runtime(scenario).node_params_file


def load_ros_params(path: Path) -> dict[str, dict[str, Any]]:
    """``{node_name: {param: value}}`` of a ROS 2 parameter file (``/**`` applies to every node)."""
    data = load_yaml(path)
    out: dict[str, dict[str, Any]] = {}
    for node, body in data.items():
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ConfigError(f"{path}: entry {node!r} must hold 'ros__parameters'")
        params = body["ros__parameters"]
        if not isinstance(params, Mapping):
            raise ConfigError(f"{path}: {node}.ros__parameters must be a mapping")
        out[str(node).lstrip("/")] = dict(params)
    return out


def node_parameters(scenario: str, node: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Parameters of ``node``: ``ros.yaml``'s ``/**``, then the scenario file's ``/**`` and ``node``, then overrides."""
    merged: dict[str, Any] = {}
    for path in (config_dir() / SHARED_PARAM_FILE, node_params_file(scenario)):
        data = load_ros_params(path)
        merged.update(data.get("**", {}))
        merged.update(data.get(node, {}))
    merged.update(overrides or {})
    return merged


def as_overrides(params: Mapping[str, Any]) -> list[Any]:
    """rclpy ``Parameter`` objects for ``Node(parameter_overrides=...)``."""
    from rclpy.parameter import Parameter

    return [Parameter(name, value=value) for name, value in params.items()]
