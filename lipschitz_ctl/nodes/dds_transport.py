"""DDS transport of the node executables: UDPv4 only, and no stale Fast DDS shared memory.

Why (measured, ``benchmarks/dds_transport.py``, decision in ``docs/decisions.md``): with
Fast DDS's shared-memory (SHM) transport — rmw_fastrtps's default, and forced by it under
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` — a peer that is SIGKILLed while it holds the
interprocess mutex of an SHM port leaves that mutex locked. Every process that pushes to the
port then blocks in ``publish()`` for the mutex's 1 s timeout, twice (push, then the
port's regeneration): the survivors' loop stalls for 2.0-2.4 s (2 of 20 recorder kills).
The timeout is compiled into Fast DDS (``BOOST_INTERPROCESS_TIMEOUT_WHEN_LOCKING_DURATION_MS``),
so no XML setting bounds it. UDP has no interprocess lock for a dead peer to hold.

:func:`udp_profile_env` therefore points Fast DDS at a shipped XML profile (UDPv4 only,
``config/fastdds_localhost_udp.xml`` or ``config/fastdds_udp.xml``) unless the user chose a
profile or ``LIPSCHITZ_CTL_DDS_TRANSPORT=fastdds`` asks for Fast DDS's defaults. Under
LOCALHOST the profile does what rmw_fastrtps does for that range (localhost interface,
127.0.0.1 as initial peer), and the range is set to ``SYSTEM_DEFAULT`` so that rmw leaves
the profile's transports alone. Such a node still talks to default-configured ROS 2 nodes (they
all have UDP too).

:func:`clean_stale_shm` removes what killed Fast DDS processes left in ``/dev/shm`` (by the
rule of ``fastdds shm clean``: a segment or port whose lock files no live process holds).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import time
from collections.abc import Iterator, Mapping
from pathlib import Path

from ..errors import ConfigError

#: ``udp`` (default): the shipped UDPv4-only profile; ``fastdds``: Fast DDS's own defaults (SHM + UDP).
CHOICE_ENV = "LIPSCHITZ_CTL_DDS_TRANSPORT"
CHOICES = ("udp", "fastdds")
#: Fast DDS 2.x reads the first, 3.x both; a user who sets either keeps their profile.
PROFILE_ENVS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
LOCALHOST_PROFILE = "fastdds_localhost_udp.xml"
UDP_PROFILE = "fastdds_udp.xml"
SHM_DIR = Path("/dev/shm")
#: A lock file younger than this is never judged (its owner may be about to lock it) [s].
SHM_MIN_AGE_S = 10.0

_SEGMENT_LOCK = re.compile(r"^(fastrtps|fastdds)_[0-9a-z]{16}_el$")
_PORT_LOCK = re.compile(r"^((?:fastrtps|fastdds)_port\d{1,5})_(el|sl)$")


def isolate_discovery() -> None:
    """Keep DDS discovery on this machine (unless the caller chose otherwise)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def udp_profile_env(env: Mapping[str, str], config_dir: Path) -> dict[str, str]:
    """The environment changes that make this process's Fast DDS participants UDPv4-only.

    Returns ``{}`` (change nothing) when ``$LIPSCHITZ_CTL_DDS_TRANSPORT`` is ``fastdds``,
    when the user set a Fast DDS profile file, when the RMW is not rmw_fastrtps_cpp, when
    discovery is OFF, or when LOCALHOST comes with ``ROS_STATIC_PEERS`` (which only rmw's
    own LOCALHOST set-up honours).

    Raises
    ------
    ConfigError
        If ``$LIPSCHITZ_CTL_DDS_TRANSPORT`` is not one of :data:`CHOICES`.
    """
    choice = env.get(CHOICE_ENV, "udp").strip().lower() or "udp"
    if choice not in CHOICES:
        raise ConfigError(f"{CHOICE_ENV}={env[CHOICE_ENV]!r}: must be one of {', '.join(CHOICES)}")
    if choice == "fastdds" or any(k in env for k in PROFILE_ENVS):
        return {}
    if env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return {}
    rng = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper()
    if not rng:
        rng = "LOCALHOST" if env.get("ROS_LOCALHOST_ONLY") == "1" else "SUBNET"
    if rng == "LOCALHOST":
        if env.get("ROS_STATIC_PEERS", "").strip():
            return {}
        return {PROFILE_ENVS[0]: str(config_dir / LOCALHOST_PROFILE), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}
    if rng in ("SUBNET", "SYSTEM_DEFAULT"):
        return {PROFILE_ENVS[0]: str(config_dir / UDP_PROFILE)}
    return {}


def use_udp_profile() -> str:
    """Apply :func:`udp_profile_env` to ``os.environ`` (before rclpy creates a participant); what it did."""
    from ..config import config_dir

    changes = udp_profile_env(os.environ, config_dir())
    os.environ.update(changes)
    if not changes:
        return "DDS transport: Fast DDS defaults or the user's profile (shared memory possible)"
    return f"DDS transport: UDPv4 only ({Path(changes[PROFILE_ENVS[0]]).name})"


@contextlib.contextmanager
def _locked_if_stale(path: Path, *, min_age_s: float, now: float) -> Iterator[bool]:
    """Yield True while holding an exclusive ``flock`` on the old lock file ``path`` (no live owner)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        yield False
        return
    try:
        if now - os.fstat(fd).st_mtime < min_age_s:
            yield False
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # a live process holds it (shared or exclusive)
            yield False
            return
        yield True
    finally:
        os.close(fd)  # also releases the lock


def _unlink(paths: list[Path]) -> list[str]:
    removed = []
    for p in paths:
        try:
            p.unlink()
            removed.append(p.name)
        except FileNotFoundError:
            pass
        except OSError:  # another user's file in the sticky /dev/shm
            pass
    return removed


def clean_stale_shm(
    shm_dir: Path = SHM_DIR, *, min_age_s: float = SHM_MIN_AGE_S, now: float | None = None
) -> list[str]:
    """Remove Fast DDS shared-memory files whose owners are dead; the names removed.

    The rule of ``fastdds shm clean`` (Fast DDS ``tools/fastdds/shm/clean.py``): every
    segment ``fastrtps_<16 chars>`` has a lock file ``…_el`` that its creator holds
    (``flock``) as long as it lives; every port ``fastrtps_port<N>`` has ``…_el`` (read
    exclusively, a unicast port) and/or ``…_sl`` (read shared, multicast) lock files held by its
    readers, and a named semaphore ``sem.fastrtps_port<N>_mutex``. A segment or port none of
    whose lock files is held is a zombie. Stricter than the tool: a port counts only if *all*
    its lock files are free; lock files younger than ``min_age_s`` are skipped (their creator
    may not have locked them yet); the files are removed while this function holds the locks.
    """
    t = time.time() if now is None else now
    try:
        names = sorted(os.listdir(shm_dir))
    except OSError:
        return []
    removed: list[str] = []
    for name in names:
        if _SEGMENT_LOCK.match(name):
            lock = shm_dir / name
            with _locked_if_stale(lock, min_age_s=min_age_s, now=t) as stale:
                if stale:
                    removed += _unlink([shm_dir / name[: -len("_el")], lock])
    ports: dict[str, list[Path]] = {}
    for name in names:
        m = _PORT_LOCK.match(name)
        if m:
            ports.setdefault(m.group(1), []).append(shm_dir / name)
    for port, locks in ports.items():
        with contextlib.ExitStack() as stack:
            if all(stack.enter_context(_locked_if_stale(lk, min_age_s=min_age_s, now=t)) for lk in locks):
                removed += _unlink([shm_dir / port, shm_dir / f"sem.{port}_mutex", *locks])
    return removed
