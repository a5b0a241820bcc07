"""Scenario configuration: ``config/<scenario>.yaml`` plus overrides.

Every scenario's parameters live in a YAML file. The CLI's ``--config FILE``
replaces that file and ``--set dotted.key=value`` overrides one value (the
value is parsed as YAML, so ``--set sim.t_final=20`` gives a float and
``--set design.poles=[-1,-2]`` a list; list entries are addressed by index,
``--set design.tunings[0].eta=0.2`` or ``design.tunings.0.eta``).

YAML is read with the YAML 1.2 rule for floats, so ``1e9`` and ``1.0e6`` are
numbers (YAML 1.1, PyYAML's default, reads them as strings).

:func:`load_scenario_config` validates the result once, against the
scenario's schema (:mod:`lipschitz_ctl.config_schemas`): type, shape and
range of every key, the constraints between keys and the memory a run of
the configured horizon needs. A bad value is a one-line :class:`ConfigError`
naming its dotted key.
"""

from __future__ import annotations

import copy
import os
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError, LipschitzCtlError

PACKAGE = "lipschitz_ctl"


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads YAML 1.2 exponent floats (``1e9``, ``1.0e6``, ``-2E-3``) as numbers."""


_Loader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789."))


def parse_yaml(text: str) -> Any:
    """Parse YAML text (safe loader, YAML 1.2 floats)."""
    return yaml.load(text, Loader=_Loader)  # _Loader is a SafeLoader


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
        data = parse_yaml(p.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{p} must hold a mapping at the top level, got {type(data).__name__}")
    return data


_INDEX = re.compile(r"\[(-?\d+)\]")


def split_key(key: str) -> list[str]:
    """``"a.b[0].c"`` or ``"a.b.0.c"`` -> ``["a", "b", "0", "c"]``."""
    return _INDEX.sub(r".\1", key.strip()).split(".")


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``"a.b.c=value"`` into ``(["a", "b", "c"], yaml(value))``."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like dotted.key=value")
    key, _, raw = text.partition("=")
    parts = split_key(key)
    if not key.strip() or any(not k for k in parts):
        raise ConfigError(f"override {text!r} has an empty key component")
    try:
        value = parse_yaml(raw)
    except yaml.YAMLError as exc:
        raise ConfigError(f"override {text!r}: value is not valid YAML ({' '.join(str(exc).split())})") from exc
    return parts, value


def _child_key(node: Any, part: str) -> Any:
    """The key/index of ``node`` that ``part`` names, or ``None`` (``"1"`` finds an int key 1 too)."""
    if isinstance(node, dict):
        if part in node:
            return part
        if re.fullmatch(r"-?\d+", part) and int(part) in node:
            return int(part)
        return None
    if isinstance(node, list) and re.fullmatch(r"\d+", part) and int(part) < len(node):
        return int(part)
    return None


def apply_overrides(cfg: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Return a deep copy of ``cfg`` with each ``dotted.key=value`` applied.

    The key path must exist already (a typo must not silently add a new,
    unused parameter); list entries are addressed by their index.
    """
    out = copy.deepcopy(dict(cfg))
    for text in overrides:
        parts, value = parse_override(text)
        node: Any = out
        for i, k in enumerate(parts):
            child = _child_key(node, k)
            if child is None:
                where = ".".join(parts[: i + 1])
                if isinstance(node, dict):
                    known = sorted(map(str, node))
                    raise ConfigError(f"override {text!r}: no key {where!r} in the configuration; known here: {known}")
                if isinstance(node, list):
                    raise ConfigError(f"override {text!r}: {where!r} is not an index of a list of {len(node)}")
                raise ConfigError(f"override {text!r}: {'.'.join(parts[:i])!r} holds a value, not keys")
            if i == len(parts) - 1:
                node[child] = value
            else:
                node = node[child]
    return out


def load_scenario_config(
    name: str, *, config_file: Path | str | None = None, overrides: Iterable[str] = ()
) -> dict[str, Any]:
    """Load the configuration of scenario ``name`` (or ``config_file``) with overrides, validated.

    Raises
    ------
    ConfigError
        A missing/malformed file, a bad override, or a value that violates the
        scenario's schema (one line naming the dotted key, what it must be and
        the value found).
    """
    from .config_schemas import validate_scenario_config

    path = Path(config_file) if config_file is not None else config_dir() / f"{name}.yaml"
    overrides = list(overrides)
    cfg = apply_overrides(load_yaml(path), overrides)
    source = f"{name} configuration" if config_file is None else f"{name} configuration {path}"
    return validate_scenario_config(name, cfg, source=source)


@contextmanager
def naming_changes(overrides: Sequence[str] = (), config_file: Path | str | None = None) -> Iterator[None]:
    """Append the configuration changes to every lipschitz_ctl error raised inside the block.

    A value can pass its schema and still make the design fail (e.g. a
    sufficient condition such as (2.48) no longer holds): the error then says
    which condition failed, and this context adds which configuration the
    user changed, e.g. ``... [with --set observer.eta=5]``.
    """
    try:
        yield
    except LipschitzCtlError as exc:
        changes = [f"--set {o}" for o in overrides]
        if config_file is not None:
            changes.insert(0, f"--config {config_file}")
        if changes and exc.args:
            exc.args = (f"{exc.args[0]} [with {' '.join(changes)}]", *exc.args[1:])
        raise


def get(cfg: Mapping[str, Any], dotted: str) -> Any:
    """Read a required dotted key, raising :class:`ConfigError` naming it when absent."""
    node: Any = cfg
    for k in dotted.split("."):
        if not isinstance(node, Mapping) or k not in node:
            raise ConfigError(f"configuration is missing required key {dotted!r}")
        node = node[k]
    return node
