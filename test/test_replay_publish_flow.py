"""``replay --publish`` under load: a reliable subscriber in another process gets every message, in order.

The player is ``lipschitz-ctl replay --publish`` (its own process, as a user runs it); the subscriber
is a separate process that handles each message slowly (1 ms of sleep per message:
about 1,000 messages/s at most, against a bag played at 4 x its 1,000 messages/s), beside a process
that keeps a core busy (``while True: pass``). Nothing is timed: the assertion is the exact count
and order; the player must wait for the subscriber (its acknowledgement window) instead of
overrunning it.
"""

from __future__ import annotations

import json
import subprocess
import sys

from lipschitz_ctl.harness.foreign_bag import ForeignBagSpec, write_foreign_bag

LISTENER = r"""
import json, sys, time
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

n = int(sys.argv[1])
ctx = Context()
rclpy.init(context=ctx)
node = Node("reliable_listener", context=ctx)
qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
js, cmd, clock = [], [], [0]

def on_js(m):
    js.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
    time.sleep(0.001)

def on_cmd(m):
    cmd.append(list(m.data))
    time.sleep(0.001)

node.create_subscription(JointState, "/joint_states", on_js, qos)
node.create_subscription(Float64MultiArray, "/effort_controller/commands", on_cmd, qos)
node.create_subscription(Clock, "/clock", lambda m: clock.__setitem__(0, clock[0] + 1), 10)
ex = SingleThreadedExecutor(context=ctx)
ex.add_node(node)
print("ready", flush=True)
deadline = time.monotonic() + 180.0
while (len(js) < n or len(cmd) < n) and time.monotonic() < deadline:
    ex.spin_once(timeout_sec=0.1)
print(json.dumps({"js": js, "cmd": cmd, "clock": clock[0]}), flush=True)
node.destroy_node()
rclpy.shutdown(context=ctx)
"""


def test_every_message_reaches_a_slow_reliable_subscriber_in_another_process_under_load(tmp_path):
    from msg_utils import bags

    bag = tmp_path / "arm_bag"
    truth = write_foreign_bag(bag, ForeignBagSpec(seconds=2.0))
    n = truth.t.size  # 1000 joint states and 1000 commands
    sent_cmd = [m for m in bags.read_raw(bag).messages if m.topic == "/effort_controller/commands"]
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, str(n)], stdout=subprocess.PIPE, text=True)
    try:
        assert listener.stdout is not None
        assert listener.stdout.readline().strip() == "ready"
        player = subprocess.run(
            [sys.executable, "-m", "lipschitz_ctl.cli", "replay", str(bag), "--publish", "--rate", "4",
             "--wait-subscribers", "1", "--ack-window", "50", "--json"],
            capture_output=True, text=True, timeout=240, check=False)
        assert player.returncode == 0, player.stderr
        r = json.loads(player.stdout)
        out, _ = listener.communicate(timeout=240)
    finally:
        for p in (busy, listener):
            if p.poll() is None:
                p.kill()
                p.wait(10)
    got = json.loads(out.strip().splitlines()[-1])
    assert r["messages"] == 2 * n and r["unmatched_topics"] == [] and r["ack_timeouts"] == 0
    assert r["ack_waits"] >= 2 * n // r["ack_window"]  # it paced itself on acknowledgements
    stamps = [ForeignBagSpec().epoch_ns + round(t * 1e9) for t in truth.t]
    assert len(got["js"]) == n and got["js"] == stamps  # every joint state, in order, the recorded stamps
    assert len(got["cmd"]) == n  # every command, in order (unlabelled arrays compared by content)
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    assert got["cmd"] == [list(deserialize_message(m.data, Float64MultiArray).data) for m in sent_cmd]
    assert got["clock"] >= 1
