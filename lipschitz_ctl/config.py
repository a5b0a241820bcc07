"""Scenario configuration: ``config/<scenario>.yaml`` plus overrides.

Every scenario's parameters live in a YAML file. The CLI's ``--config FILE``
replaces that file and ``--set dotted.key=value`` overrides one value (the
value is parsed as YAML, so ``--set sim.t_final=20`` gives a float and
``--set design.poles=[-1,-2]`` a list).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

PACKAGE = "lipschitz_ctl"


def _installed_data_config() -> Path | None:
    """``<prefix>/share/lipschitz_ctl/config`` as installed by pip from the wheel's data files."""
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        files = distribution(PACKAGE).files or []
    except PackageNotFoundError:
        return None
    for f in files:
        if tuple(f.parts[-4:-1]) == ("share", PACKAGE, "config"):
            path = Path(str(f.locate())).resolve().parent
            if path.is_dir():
                return path
    return None


def config_dir() -> Path:
    """Directory holding the shipped YAML files.

    Order: ``$LIPSCHITZ_CTL_CONFIG_DIR``; the source tree's ``config/`` (an
    editable install or a checkout); the data files of a pip-installed wheel
    (``<prefix>/share/lipschitz_ctl/config``); the ament share directory
    (colcon install).
    """
    env = os.environ.get("LIPSCHITZ_CTL_CONFIG_DIR")
    if env:
        return Path(env)
    source = Path(__file__).resolve().parents[1] / "config"
    if source.is_dir():
        return source
    installed = _installed_data_config()
    if installed is not None:
        return installed
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE)) / "config"
    except Exception as exc:  # pragma: no cover - only without any install
        raise ConfigError(f"cannot locate the config directory ({exc})") from exc


def load_yaml(path: Path | str) -> dict[str, Any]:
    """Load a YAML mapping from ``path``.

    Raises
    ------
    ConfigError
        If the file is missing, is not valid YAML or is not a mapping.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file not found: {p}")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{p} must hold a mapping at the top level, got {type(data).__name__}")
    return data


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``"a.b.c=value"`` into ``(["a", "b", "c"], yaml(value))``."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like dotted.key=value")
    key, _, raw = text.partition("=")
    parts = [k for k in key.strip().split(".")]
    if not key.strip() or any(not k for k in parts):
        raise ConfigError(f"override {text!r} has an empty key component")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as exc:
        raise ConfigError(f"override {text!r}: value is not valid YAML ({exc})") from exc
    return parts, value


def apply_overrides(cfg: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Return a deep copy of ``cfg`` with each ``dotted.key=value`` applied.

    The key path must exist already (a typo must not silently add a new,
    unused parameter).
    """
    out = copy.deepcopy(dict(cfg))
    for text in overrides:
        parts, value = parse_override(text)
        node: Any = out
        for i, k in enumerate(parts[:-1]):
            if not isinstance(node, dict) or k not in node:
                raise ConfigError(
                    f"override {text!r}: no key {'.'.join(parts[: i + 1])!r} in the configuration"
                )
            node = node[k]
        if not isinstance(node, dict) or parts[-1] not in node:
            known = sorted(node) if isinstance(node, dict) else []
            raise ConfigError(f"override {text!r}: no key {'.'.join(parts)!r}; known here: {known}")
        node[parts[-1]] = value
    return out


def load_scenario_config(
    name: str, *, config_file: Path | str | None = None, overrides: Iterable[str] = ()
) -> dict[str, Any]:
    """Load the configuration of scenario ``name`` (or ``config_file``) with overrides."""
    path = Path(config_file) if config_file is not None else config_dir() / f"{name}.yaml"
    return apply_overrides(load_yaml(path), overrides)


def get(cfg: Mapping[str, Any], dotted: str) -> Any:
    """Read a required dotted key, raising :class:`ConfigError` naming it when absent."""
    node: Any = cfg
    for k in dotted.split("."):
        if not isinstance(node, Mapping) or k not in node:
            raise ConfigError(f"configuration is missing required key {dotted!r}")
        node = node[k]
    return node
