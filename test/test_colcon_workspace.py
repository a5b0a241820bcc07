"""A fresh colcon workspace with the package under src/: `colcon build/test --packages-select lipschitz_ctl`.

What a ROS user runs (colcon-common-extensions, pinned in requirements.txt). The
build must install the node executables where `ros2 run` finds them; `colcon
test` must run the package's pytest suite (here a three-file subset, one of them real-ROS, through
``--pytest-args``, which is how colcon forwards a selection: the whole suite is
already `make test`, running it twice would double CI time).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from lipschitz_ctl.node_launcher import NODES

REPO = Path(__file__).resolve().parents[1]
COLCON = Path(sys.executable).parent / "colcon"
SKIP = {".git", ".venv", "build", "install", "log", "out", "__pycache__", ".mypy_cache", ".ruff_cache",
        ".pytest_cache", "_build", "_generated", "bags"}


def _colcon(ws: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLCON_HOME=str(ws / ".colcon_home"), PATH=f"{COLCON.parent}:{os.environ['PATH']}")
    env.pop("AMENT_PREFIX_PATH", None)
    return subprocess.run([str(COLCON), *args], cwd=ws, env=env, capture_output=True, text=True, timeout=900)


def test_colcon_build_and_test_in_a_fresh_workspace(tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    shutil.copytree(REPO, ws / "src" / "lipschitz_ctl", ignore=lambda d, names: [n for n in names if n in SKIP])

    built = _colcon(ws, "build", "--packages-select", "lipschitz_ctl")
    assert built.returncode == 0, built.stdout + built.stderr
    assert "1 package finished" in built.stdout
    prefix = ws / "install" / "lipschitz_ctl"
    for exe in (*NODES, "lipschitz-ctl"):
        path = prefix / "lib" / "lipschitz_ctl" / exe
        assert path.is_file() and os.access(path, os.X_OK), exe
    share = prefix / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "lipschitz_ctl").is_file()
    assert (share / "lipschitz_ctl" / "package.xml").is_file()
    assert (share / "lipschitz_ctl" / "config" / "megatorque_nodes.yaml").is_file()
    # `ros2 run lipschitz_ctl plant` = <prefix of the package in the ament index>/lib/lipschitz_ctl/plant
    found = subprocess.run(
        [sys.executable, "-c", "from ament_index_python.packages import get_package_prefix as g; "
         "print(g('lipschitz_ctl'))"],
        env=dict(os.environ, AMENT_PREFIX_PATH=str(prefix)), capture_output=True, text=True, timeout=120)
    assert found.stdout.strip() == str(prefix), found.stderr

    tested = _colcon(ws, "test", "--packages-select", "lipschitz_ctl",
                     "--pytest-args", "test/test_seeding.py", "test/test_delta.py", "test/test_ros_smoke.py")
    assert tested.returncode == 0, tested.stdout + tested.stderr
    report = ET.parse(ws / "build" / "lipschitz_ctl" / "pytest.xml").getroot()
    suite = report if report.tag == "testsuite" else report.find("testsuite")
    assert suite is not None
    assert int(suite.get("tests", 0)) >= 10 and int(suite.get("failures", 1)) == 0 and int(suite.get("errors", 1)) == 0
    names = {case.get("classname", "") for case in suite.iter("testcase")}
    assert any("test_seeding" in n for n in names) and any("test_delta" in n for n in names)
    # the ROS tests find the node executables in the workspace's install/, not the checkout's
    assert any("test_ros_smoke" in n for n in names)
    summary = _colcon(ws, "test-result", "--test-result-base", "build/lipschitz_ctl")
    assert "0 errors, 0 failures" in summary.stdout, summary.stdout
