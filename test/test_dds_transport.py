"""Which Fast DDS profile the node executables pick (lipschitz_ctl/nodes/dds_transport.py), and the profiles."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from lipschitz_ctl.config import config_dir
from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.nodes.dds_transport import LOCALHOST_PROFILE, UDP_PROFILE, udp_profile_env

CFG = Path("/cfg")
NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
LOCAL = {"FASTRTPS_DEFAULT_PROFILES_FILE": f"/cfg/{LOCALHOST_PROFILE}",
         "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}


@pytest.mark.parametrize(("env", "want"), [
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, LOCAL),
    ({"ROS_LOCALHOST_ONLY": "1"}, LOCAL),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "subnet"}, {"FASTRTPS_DEFAULT_PROFILES_FILE": f"/cfg/{UDP_PROFILE}"}),
    ({}, {"FASTRTPS_DEFAULT_PROFILES_FILE": f"/cfg/{UDP_PROFILE}"}),  # Jazzy's default range is SUBNET
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}, {"FASTRTPS_DEFAULT_PROFILES_FILE": f"/cfg/{UDP_PROFILE}"}),
    # the user's choices win
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}, {}),
    ({"FASTDDS_DEFAULT_PROFILES_FILE": ""}, {}),
    ({"LIPSCHITZ_CTL_DDS_TRANSPORT": "fastdds"}, {}),
    ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, {}),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": "10.0.0.2"}, {}),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}, {}),
])
def test_profile_choice(env, want):
    assert udp_profile_env(env, CFG) == want


def test_unknown_transport_choice_is_a_one_line_error():
    with pytest.raises(ConfigError, match=r"^LIPSCHITZ_CTL_DDS_TRANSPORT='shm': must be one of udp, fastdds$"):
        udp_profile_env({"LIPSCHITZ_CTL_DDS_TRANSPORT": "shm"}, CFG)


@pytest.mark.parametrize("name", [LOCALHOST_PROFILE, UDP_PROFILE])
def test_shipped_profiles_are_udpv4_only_default_participant_profiles(name):
    root = ET.parse(config_dir() / name).getroot()
    types = [t.text for t in root.iterfind(".//f:transport_descriptor/f:type", NS)]
    assert types == ["UDPv4"]
    part = root.find(".//f:participant", NS)
    assert part is not None and part.get("is_default_profile") == "true"
    assert part.findtext("f:rtps/f:useBuiltinTransports", namespaces=NS) == "false"
    ids = [t.text for t in part.iterfind("f:rtps/f:userTransports/f:transport_id", NS)]
    assert ids == [root.findtext(".//f:transport_descriptor/f:transport_id", namespaces=NS)]
    if name == LOCALHOST_PROFILE:
        assert [a.text for a in root.iterfind(".//f:interfaceWhiteList/f:address", NS)] == ["127.0.0.1"]
        assert root.findtext(".//f:initialPeersList/f:locator/f:udpv4/f:address", namespaces=NS) == "127.0.0.1"
