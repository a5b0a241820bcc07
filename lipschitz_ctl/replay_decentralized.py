"""``lipschitz-ctl replay BAG`` for a decentralized run (Chapter 3): every local controller over its own yᵢ.

The bag of a ``large-scale-are|large-scale-lmi`` run holds ``/subsystem_<i>/y``
and ``/subsystem_<i>/u`` for every subsystem. Replay feeds the recorded yᵢ, in
stamp order, to a fresh :class:`~lipschitz_ctl.controllers.decentralized.LocalController`
(3.43)/(3.44) with the scenario's gains, as the ``controller_<i>`` node did, and
compares each uᵢ with the one the node published: a lockstep bag is reproduced
exactly. The scenario comes from the epoch of ``/plant/origin``
(``large-scale-are/…``) unless given.
"""

from __future__ import annotations

import re
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from msg_utils import bags
from msg_utils.topics import CLOCK, ORIGIN, subsystem_input, subsystem_output

from .errors import BagError, ConfigError

_OUTPUT = re.compile(r"^/subsystem_(\d+)/y$")
ROUTES = {"large-scale-are": "are", "large-scale-lmi": "lmi"}


def subsystem_count(counts: Mapping[str, int]) -> int:
    """Number of ``/subsystem_<i>/y`` topics among a bag's topic counts (0: not a decentralized bag)."""
    return sum(1 for t in counts if _OUTPUT.match(t))


def is_decentralized_bag(bag: Path | str) -> bool:
    """True if the bag's metadata lists per-subsystem output topics (reads no message data)."""
    counts: dict[str, int] = {}
    try:
        for _ in bags.iter_raw(bag, [ORIGIN], counts=counts):
            pass
    except BagError:
        return False
    return subsystem_count(counts) > 0


def _arrays(messages: list[bags.RawMessage], topic: str) -> dict[float, np.ndarray] | None:
    """The labelled arrays of ``topic`` by stamp (None if absent)."""
    from msg_utils.batch_decode import decode_arrays

    raws = [m.data for m in messages if m.topic == topic]
    if not raws:
        return None
    batch = decode_arrays(raws)
    return {float(s): batch.values[i] for i, s in enumerate(batch.stamp)}


def _scenario_from_origin(messages: list[bags.RawMessage]) -> str:
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Header

    for m in messages:
        if m.topic == ORIGIN:
            epoch = deserialize_message(m.data, Header).frame_id
            return str(epoch).split("/", 1)[0]
    raise BagError(f"the bag has no {ORIGIN} to tell the scenario from: pass --scenario")


def replay_decentralized(bag: Path | str, *, scenario: str | None = None, cfg: Mapping[str, Any] | None = None,
                         recover: bool = False) -> dict[str, Any]:
    """Replay every subsystem's controller over its recorded outputs; compare with the recorded inputs.

    Returns a JSON-able mapping: scenario, mode, subsystems, samples per subsystem, per-subsystem
    ``max_abs_diff`` and ``identical``, ``replay_s`` and speed (× the recorded duration).

    Raises
    ------
    BagError
        Unreadable bag, no per-subsystem topics, or a subsystem count the scenario does not have.
    ConfigError
        A scenario that is not a decentralized one.
    """
    from .config import get, load_scenario_config
    from .controllers.decentralized import LocalController
    from .scenarios.large_scale import decentralized_gains

    t_load = time.perf_counter()
    rec = bags.read_raw(bag, None, recover=recover)
    counts = rec.bag_counts or bags.topic_counts(rec.messages)
    n = subsystem_count(counts)
    if n == 0:
        raise BagError(f"bag {bag} holds no /subsystem_<i>/y topics: not a decentralized run")
    name = scenario or _scenario_from_origin(rec.messages)
    if name not in ROUTES:
        raise ConfigError(f"scenario {name!r} is not a decentralized one; known {sorted(ROUTES)}")
    cfg = cfg if cfg is not None else load_scenario_config(name)
    plant, K, L = decentralized_gains(cfg, ROUTES[name])
    if n != len(plant.A):
        raise BagError(f"bag {bag} has {n} subsystems, scenario {name} has {len(plant.A)}")
    dt = float(get(cfg, "sim.dt"))
    xhat0 = float(get(cfg, "plant.xhat0"))
    ys = [_arrays(rec.messages, subsystem_output(i + 1)) for i in range(n)]
    us = [_arrays(rec.messages, subsystem_input(i + 1)) for i in range(n)]
    load_s = time.perf_counter() - t_load
    t0 = time.perf_counter()
    per: list[dict[str, Any]] = []
    stamps_all: list[float] = []
    for i in range(n):
        y, u = ys[i], us[i]
        if y is None or u is None:
            raise BagError(f"bag {bag}: subsystem {i + 1} has no decodable /subsystem_{i + 1}/y or /u")
        local = LocalController(plant.A[i], plant.B[i], plant.C[i], K[i], L[i], xhat0=np.full(plant.sizes[i], xhat0))
        stamps = sorted(y)
        stamps_all.extend(stamps)
        mine = {s: local.step(s, dt, y[s]) for s in stamps}
        common = [s for s in stamps if s in u]
        diff = np.array([np.abs(mine[s] - u[s]) for s in common]) if common else np.zeros(0)
        per.append({"subsystem": i + 1, "replayed": len(mine), "recorded": len(u), "matched": len(common),
                    "max_abs_diff": float(diff.max()) if diff.size else None,
                    "identical": bool(diff.size) and float(diff.max()) == 0.0})
    replay_s = time.perf_counter() - t0
    duration = (max(stamps_all) - min(stamps_all) + dt) if stamps_all else 0.0
    return {
        "bag": str(bag),
        "scenario": name,
        "complete": rec.complete,
        "mode": "lockstep" if counts.get(CLOCK, 0) else "realtime",
        "subsystems": n,
        "load_s": load_s,
        "replay_s": replay_s,
        "speed_x_realtime": duration / replay_s if replay_s > 0 else None,
        "inputs_vs_live": per,
        "identical": all(p["identical"] for p in per),
    }
