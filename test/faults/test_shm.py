"""Issue 10, item 10: SIGKILLed nodes leave no Fast DDS shared memory that could stall a new run.

What the fix guarantees (lipschitz_ctl/nodes/dds_transport.py, docs/decisions.md):

* the node executables use UDPv4 only, so they map no shared memory at all, a SIGKILL leaves no
  SHM port or segment of their domain behind, and a new run on the same domain is exact;
* with Fast DDS's defaults (``LIPSCHITZ_CTL_DDS_TRANSPORT=fastdds``) a killed node does leave
  SHM files; the next node start removes those no live process holds (the lock check is done
  here independently, through ``/proc/locks``) and keeps the live ones.
"""

from __future__ import annotations

import fcntl
import os
import re
import signal
from pathlib import Path

from lipschitz_ctl.nodes.dds_transport import clean_stale_shm
from msg_utils import bags

SHM = Path("/dev/shm")
OLD = 1_000_000.0  # an mtime long past [s since the epoch]


def shm_files_mapped(pid: int) -> set[str]:
    out = set()
    for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
        path = line.split()[-1]
        if path.startswith("/dev/shm/fast"):
            out.add(Path(path).name)
    return out


def domain_ports(domain_id: int) -> list[str]:
    """SHM port files of ``domain_id`` (Fast DDS uses the RTPS port numbers 7400 + 250 d + ...)."""
    lo, hi = 7400 + 250 * domain_id, 7400 + 250 * (domain_id + 1)
    ports = (re.fullmatch(r"fast(?:rtps|dds)_port(\d+)", n) for n in os.listdir(SHM))
    return [m[0] for m in ports if m and lo <= int(m[1]) < hi]


def lock_holders() -> dict[int, set[int]]:
    """``{inode: pids}`` of the locks held by live processes (``/proc/locks``: ``... pid maj:min:inode ...``)."""
    out: dict[int, set[int]] = {}
    for line in Path("/proc/locks").read_text().splitlines():
        fields = line.split()[1:] if "->" not in line else line.split()[2:]
        out.setdefault(int(fields[4].rsplit(":", 1)[1]), set()).add(int(fields[3]))
    return out


def locked_inodes() -> set[int]:
    """Inodes with a lock held by a live process."""
    return set(lock_holders())


def holders(name: str) -> set[int]:
    """Pids holding a lock file of SHM segment ``name``."""
    held = lock_holders()
    return set().union(*(held.get(lk.stat().st_ino, set()) for lk in lock_files(name)))


def lock_files(name: str) -> list[Path]:
    return [p for p in (SHM / f"{name}_el", SHM / f"{name}_sl") if p.exists()]


def test_cleaner_removes_only_unlocked_old_segments_and_ports(tmp_path):
    d = tmp_path
    now = 2_000_000.0

    def make(*names: str, age: float = 100.0) -> None:
        for n in names:
            (d / n).write_bytes(b"x")
            os.utime(d / n, (now - age, now - age))

    make("fastrtps_0123456789abcdef", "fastrtps_0123456789abcdef_el")  # dead owner
    make("fastrtps_fedcba9876543210", "fastrtps_fedcba9876543210_el")  # live owner (lock held below)
    make("fastrtps_00000000aaaaaaaa", "fastrtps_00000000aaaaaaaa_el", age=1.0)  # too young to judge
    make("fastrtps_port7410", "fastrtps_port7410_el", "sem.fastrtps_port7410_mutex")  # dead unicast port
    make("fastrtps_port7400", "fastrtps_port7400_sl", "fastrtps_port7400_el", "sem.fastrtps_port7400_mutex")
    make("fastrtps_port7420", "unrelated_file")  # a port without lock files; not Fast DDS
    held = [open(d / "fastrtps_fedcba9876543210_el", "rb"), open(d / "fastrtps_port7400_sl", "rb")]
    try:
        fcntl.flock(held[0], fcntl.LOCK_EX | fcntl.LOCK_NB)
        fcntl.flock(held[1], fcntl.LOCK_SH | fcntl.LOCK_NB)  # a live multicast reader
        removed = clean_stale_shm(d, min_age_s=10.0, now=now)
    finally:
        for f in held:
            f.close()
    assert sorted(removed) == sorted([
        "fastrtps_0123456789abcdef", "fastrtps_0123456789abcdef_el",
        "fastrtps_port7410", "sem.fastrtps_port7410_mutex", "fastrtps_port7410_el",
    ])
    assert sorted(os.listdir(d)) == sorted([
        "fastrtps_fedcba9876543210", "fastrtps_fedcba9876543210_el",
        "fastrtps_00000000aaaaaaaa", "fastrtps_00000000aaaaaaaa_el",
        "fastrtps_port7400", "fastrtps_port7400_sl", "fastrtps_port7400_el", "sem.fastrtps_port7400_mutex",
        "fastrtps_port7420", "unrelated_file",
    ])
    assert clean_stale_shm(tmp_path / "missing") == []


def test_sigkilled_graph_leaves_no_shared_memory_and_the_next_run_on_its_domain_is_exact(launch):
    g = launch("realtime")
    # port files of this domain that exist already (zombies of other programs' killed runs) are not ours
    before = {n: (SHM / n).stat().st_ino for n in domain_ports(g.domain_id)}
    procs = [g.start(n) for n in ("observer", "estimator", "controller")]
    procs.append(g.start("recorder", bag_dir=str(g.workdir), bag_name="killed"))
    procs.append(g.start("plant", start_subscribers=4, start_delay_s=0.5))
    probe = g.probe()
    states = probe.subscribe("/joint_states")
    probe.spin_until(lambda: len(states) >= 500, 90, "the loop running")
    assert {p.name: shm_files_mapped(p.pid) for p in procs} == {p.name: set() for p in procs}
    for p in procs:
        assert p.kill() == -signal.SIGKILL
    # nothing stale of this domain in /dev/shm: the only new port files are the probe's (this process, SHM on)
    held = locked_inodes()
    new = [n for n in domain_ports(g.domain_id) if before.get(n) != (SHM / n).stat().st_ino]
    assert [n for n in new if not any(lk.stat().st_ino in held for lk in lock_files(n))] == []
    # a new lockstep run on the same domain: every sample of it goes around the loop and into the bag
    g2 = launch("lockstep", domain_id=g.domain_id)
    rec = g2.start("recorder", bag_dir=str(g2.workdir), bag_name="next")
    others = [g2.start(n) for n in ("observer", "estimator", "controller")]
    # the start-up handshake (not a subscriber count: the killed graph's participants linger in the
    # graph for their lease and would be counted)
    plant = g2.start("plant", duration_s=0.4, start_nodes=["observer", "estimator", "controller", "recorder"],
                     shutdown_when_done=True)
    assert plant.wait(90) == 0, plant.tail()
    for p in [rec, *others]:
        p.send(signal.SIGINT)
        assert p.wait(20) == 0, p.tail()
    counts = bags.topic_counts(list(bags.iter_raw(g2.workdir / "next")))
    assert all(counts[t] == 200 for t in ("/joint_states", "/joint_commands", "/estimator/estimate",
                                           "/observer/state")), {**counts, "plant": plant.output()[-3000:]}


def test_next_node_start_removes_what_killed_shm_nodes_left_and_keeps_live_files(launch):
    g = launch("realtime", env={"LIPSCHITZ_CTL_DDS_TRANSPORT": "fastdds"})  # Fast DDS defaults: SHM on
    procs = [g.start(n) for n in ("observer", "estimator", "controller")]
    probe = g.probe()  # this process: a live SHM participant of the same domain
    probe.wait_for_nodes(["observer", "estimator", "controller"], 60)
    pids = {p.pid for p in procs}

    def mapped_segments() -> set[str]:
        return set().union(*(shm_files_mapped(p.pid) for p in procs))

    def ready() -> bool:  # every node has its own segment and has mapped this process's (discovery done)
        owners = [holders(n) for n in mapped_segments()]
        return all(any(pid in o for o in owners) for pid in pids) and any(os.getpid() in o for o in owners)

    probe.spin_until(ready, 60, "the nodes' own SHM segments and this process's mapped by them")
    mapped = mapped_segments()
    assert mapped, "Fast DDS defaults should map shared memory"
    for p in procs:
        p.kill()
    # the lock files of what they mapped, aged (the cleaner never judges lock files younger than 10 s)
    locks = {name: lock_files(name) for name in mapped}
    for paths in locks.values():
        for lk in paths:
            os.utime(lk, (OLD, OLD))
    held = locked_inodes()
    stale = {n for n, paths in locks.items() if paths and all(lk.stat().st_ino not in held for lk in paths)}
    live = {n for n, paths in locks.items() if any(lk.stat().st_ino in held for lk in paths)}
    assert len(stale) >= 3, (stale, live)  # at least each killed participant's own segment
    assert live, "the probe's own SHM files are live"
    fresh = g.start("observer", name="observer-fresh", env={"LIPSCHITZ_CTL_DDS_TRANSPORT": "udp"})  # no new SHM
    fresh.wait_for_output(r"removed \d+ stale Fast DDS shared-memory files", 60)
    assert all(not (SHM / n).exists() for n in stale), [n for n in stale if (SHM / n).exists()]
    assert all(not lk.exists() for n in stale for lk in locks[n])
    assert all((SHM / n).exists() for n in live)
    fresh.send(signal.SIGINT)
    assert fresh.wait(20) == 0, fresh.tail()

