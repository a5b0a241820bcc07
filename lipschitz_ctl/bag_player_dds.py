"""DDS settings of the bag player (``replay --publish``): acknowledgements within milliseconds.

``Publisher.wait_for_all_acked`` returns when every matched reliable reader has
acknowledged; readers acknowledge in answer to the writer's heartbeats, and
Fast DDS's default heartbeat period is 3 s (measured here: 50 messages to a
subscriber in another process took 2.7-3.0 s per wait; with a 5-ms heartbeat
0.003-0.011 s). rclpy cannot set the heartbeat, so the player points Fast DDS
at an XML profile that sets it for the writers of its process. The profile is
read when the process creates its first DDS participant: effective for the
``lipschitz-ctl`` process, not for a process that already used ROS.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

#: Heartbeat period of the player's writers [ns].
HEARTBEAT_NS = 5_000_000

PROFILE = f"""<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="lipschitz_ctl_bag_player" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>{HEARTBEAT_NS}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def use_fast_heartbeat() -> str | None:
    """Point Fast DDS at the player's profile unless the user set one; returns the profile path or None.

    Without effect for another RMW than ``rmw_fastrtps_cpp`` and after the
    process's first DDS participant (see the module notes).
    """
    if os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return None
    if any(os.environ.get(v) for v in PROFILE_VARS):
        return None
    path = Path(tempfile.gettempdir()) / f"lipschitz_ctl_bag_player_{os.getuid()}.xml"
    if not path.exists() or path.read_text() != PROFILE:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(PROFILE)
        tmp.replace(path)
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path)
    return str(path)
