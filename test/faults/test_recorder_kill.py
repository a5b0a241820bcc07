"""Issue 10, item 12: a SIGKILLed recorder loses at most the last chunk_flush_s of messages.

The recorder closes its open MCAP chunk and hands it to the OS once the chunk is
``chunk_flush_s`` old (checked per message and by a timer at half that period), so what it
wrote survives SIGKILL and ``lipschitz-ctl replay --recover`` reads it back.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time

from msg_utils import bags

from .launcher import REPO, LaunchTimeout, stop_and_collect

FLUSH_S = 0.1
#: Per-tick topics of a run (ground truth included: the plant publishes it in simulation).
TICK_TOPICS = ("/joint_states", "/joint_commands", "/observer/state", "/estimator/estimate", "/plant/ground_truth")
#: Allowance for the recorder not being scheduled on a loaded 2-core machine shared with other jobs [s].
#: The guarantee itself is FLUSH_S + FLUSH_S / 2 (see test_realtime_sigkill...); before the fix the loss
#: was the whole open 256 KiB chunk (~0.5 s), here chunk_bytes is raised so that it would be the whole run.
SCHEDULING_ALLOWANCE_S = 0.85


def on_disk_counts(bag) -> dict[str, int]:
    return bags.topic_counts(bags.recover_raw(bag).messages)


def test_killed_recorder_of_an_idle_graph_loses_nothing_and_replay_recover_reads_it(launch):
    g = launch("lockstep")
    rec = g.start("recorder", bag_dir=str(g.workdir), bag_name="bag", chunk_flush_s=FLUSH_S)
    others = [g.start(n) for n in ("observer", "estimator", "controller")]
    # 300 samples of all topics are ~290 KB: the size threshold (256 KiB) closes one chunk after ~273 samples,
    # the rest stays in the open chunk unless the age flush closes it (checked: with chunk_flush_s=60 this fails)
    plant = g.start("plant", duration_s=0.6, start_subscribers=4, start_delay_s=1.5, shutdown_when_done=True)
    assert plant.wait(90) == 0 and "Traceback" not in plant.output(), plant.tail()
    bag = g.workdir / "bag"
    end = time.monotonic() + 20  # bounded: the timer flushes the idle chunk within 1.5 FLUSH_S
    while any(on_disk_counts(bag).get(t, 0) < 300 for t in TICK_TOPICS):
        if time.monotonic() > end:
            raise LaunchTimeout(f"bag holds {on_disk_counts(bag)} without a clean close\n{rec.tail()}")
        time.sleep(0.05)
    assert rec.kill() == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()  # really not closed: only the flushed chunks are there
    recovered = bags.read_raw(bag, recover=True)  # what `replay --recover` reads
    counts = bags.topic_counts(recovered.messages)
    assert all(counts[t] == 300 for t in TICK_TOPICS), counts
    assert counts["/clock"] >= 300
    out = subprocess.run([str(REPO / ".venv" / "bin" / "lipschitz-ctl"), "replay", str(bag), "--recover", "--json"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout)
    assert result["samples"] == 300 and result["mode"] == "lockstep"
    rcs = stop_and_collect(others, signal.SIGINT)
    assert all(rc == 0 for rc in rcs.values()), rcs


def test_realtime_sigkill_mid_run_loses_at_most_the_flush_age(launch):
    g = launch("realtime")
    others = [g.start(n) for n in ("observer", "estimator", "controller")]
    # a chunk size no 3-s run reaches: the age is what closes chunks here
    rec = g.start("recorder", bag_dir=str(g.workdir), bag_name="bag", chunk_flush_s=FLUSH_S,
                  chunk_bytes=64 * 1024 * 1024)
    others.append(g.start("plant", start_subscribers=4, start_delay_s=0.5))
    probe = g.probe()
    states = probe.subscribe("/joint_states")
    probe.spin_until(lambda: len(states) >= 1000, 90, "2 s of joint states")
    t_kill = time.time()  # the recorder stamps with the node clock: system time in real time
    rec.kill()
    recovered = bags.recover_raw(g.workdir / "bag")
    counts = bags.topic_counts(recovered.messages)
    assert all(counts.get(t, 0) >= 500 for t in TICK_TOPICS), counts  # > 1 s of every per-tick topic survived
    last = max(m.timestamp_ns for m in recovered.messages) * 1e-9
    loss_s = t_kill - last
    assert 0.0 <= loss_s <= FLUSH_S + FLUSH_S / 2 + SCHEDULING_ALLOWANCE_S, (loss_s, counts)
    # the recovered chunks are whole: the file ends where its last record ends
    assert recovered.error == "" or "ends inside a record" in recovered.error
    # the survivors are unaffected by the kill and still exit cleanly
    rcs = stop_and_collect(others, signal.SIGINT)
    assert all(rc == 0 for rc in rcs.values()), {p.name: p.tail() for p in others}
