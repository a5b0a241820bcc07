"""Packaging for pip users: the wheel and sdist, installed into a fresh venv without ROS 2.

Builds both with ``python -m build`` (without build isolation: the pinned
setuptools of the project venv, so the test needs no index beyond set-up's),
installs the wheel into a new venv that has no ROS 2 and no source tree on its
path, and runs what a control researcher runs there.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import venv
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
import tomllib

from lipschitz_ctl.node_launcher import NODES

REPO = Path(__file__).resolve().parents[1]
CACHE = Path.home() / ".cache" / "pip"  # pip's own cache, reused (no download twice)
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def test_metadata_agrees_with_package_xml_and_the_node_launcher() -> None:
    version = ET.parse(REPO / "package.xml").getroot().findtext("version")
    assert PYPROJECT["version"] == version
    assert set(PYPROJECT["scripts"]) == {"lipschitz-ctl", *NODES}
    from lipschitz_ctl.nodes import entry

    for node in NODES:
        assert PYPROJECT["scripts"][node] == f"lipschitz_ctl.node_launcher:{node}"
        assert callable(getattr(entry, f"{node}_main"))


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(REPO)],
                   check=True, capture_output=True, timeout=600)
    return out


def test_wheel_and_sdist_contents(dist: Path) -> None:
    version = PYPROJECT["version"]
    wheel = dist / f"lipschitz_ctl-{version}-py3-none-any.whl"
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        meta = z.read(f"lipschitz_ctl-{version}.dist-info/METADATA").decode()
        scripts = z.read(f"lipschitz_ctl-{version}.dist-info/entry_points.txt").decode()
    data = f"lipschitz_ctl-{version}.data/data/share"
    assert f"{data}/ament_index/resource_index/packages/lipschitz_ctl" in names
    assert f"{data}/lipschitz_ctl/package.xml" in names
    assert f"{data}/lipschitz_ctl/config/flexible-link.yaml" in names
    assert "lipschitz_ctl/design/riccati.py" in names and "msg_utils/bags.py" in names
    for dep in ("numpy", "scipy", "control", "matplotlib", "PyYAML", "rich"):
        assert f"Requires-Dist: {dep}>=" in meta
    assert 'Requires-Dist: rosbags>=0.10; extra == "ros"' in meta
    assert 'Requires-Dist: cvxpy>=1.4; extra == "lmi"' in meta
    requires = [line for line in meta.splitlines() if line.startswith("Requires-Dist:")]
    assert not any("rclpy" in r or r.startswith("Requires-Dist: ros-") for r in requires)  # ROS 2 comes from ROS
    assert "lipschitz-ctl = lipschitz_ctl.cli:main" in scripts
    with tarfile.open(dist / f"lipschitz_ctl-{version}.tar.gz") as t:
        members = {m.name.split("/", 1)[1] for m in t.getmembers() if "/" in m.name}
    for path in ("package.xml", "setup.py", "setup.cfg", "resource/lipschitz_ctl", "test/conftest.py",
                 "benchmarks/data/carex/carex_20_data.npz", "config/megatorque.yaml"):
        assert path in members, path


def _clean_env(root: Path) -> dict[str, str]:
    """The environment of a fresh shell: nothing of this checkout or of a colcon workspace on the path."""
    keep = {k: v for k, v in os.environ.items() if k.startswith(("PIP_", "LANG", "LC_")) or k in ("TMPDIR",)}
    return {**keep, "PATH": str(root / "venv" / "bin") + ":/usr/bin:/bin", "HOME": str(root)}


@pytest.fixture(scope="module")
def fresh_venv(dist: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("fresh")
    venv.EnvBuilder(with_pip=True, system_site_packages=False).create(root / "venv")
    py = root / "venv" / "bin" / "python"
    wheel = next(dist.glob("*.whl"))
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-compile", "--disable-pip-version-check",
                    str(wheel)], check=True, capture_output=True, timeout=900, cwd=root,
                   env={**_clean_env(root), "PIP_CACHE_DIR": os.environ.get("PIP_CACHE_DIR", str(CACHE))})
    return root


def _run(root: Path, *cmd: str) -> subprocess.CompletedProcess[str]:
    exe = root / "venv" / "bin" / cmd[0]
    return subprocess.run([str(exe), *cmd[1:]], capture_output=True, text=True, timeout=600, cwd=root,
                          env=_clean_env(root))


def test_fresh_venv_has_no_ros_and_no_source_tree(fresh_venv: Path) -> None:
    probe = _run(fresh_venv, "python", "-c",
                 "import importlib.util, lipschitz_ctl; print(lipschitz_ctl.__file__); "
                 "print(importlib.util.find_spec('rclpy'))")
    assert probe.returncode == 0, probe.stderr
    where, rclpy = probe.stdout.split()
    assert str(fresh_venv / "venv") in where and rclpy == "None"


def test_cli_list_and_design_from_the_wheel(fresh_venv: Path) -> None:
    from lipschitz_ctl.scenarios import all_scenarios

    listed = _run(fresh_venv, "lipschitz-ctl", "list", "--json")
    assert listed.returncode == 0, listed.stderr
    assert [s["name"] for s in json.loads(listed.stdout)] == list(all_scenarios())
    design = _run(fresh_venv, "lipschitz-ctl", "design", "flexible-link", "--json")
    assert design.returncode == 0, design.stderr
    out = json.loads(design.stdout)
    # Example 2.1's printed δ's (DESIGN.md: 0.838860 and 0.355163), from the installed config/ data files
    assert out["delta_o"] == pytest.approx(0.838860, abs=5e-7)
    assert out["delta_c"] == pytest.approx(0.355163, abs=5e-7)
    # and the same design as this checkout computes in-process
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.scenarios import get_scenario

    here = get_scenario("flexible-link").design(load_scenario_config("flexible-link"))
    assert isinstance(here, dict)
    assert out["P_o"] == pytest.approx(here["P_o"], rel=1e-12)


def test_library_call_from_the_wheel(fresh_venv: Path) -> None:
    code = (
        "import json, numpy as np\n"
        "from lipschitz_ctl.design import observer_procedure, solve_are_details\n"
        "A = np.array([[0, 1.0], [-2, -3]]); R = 0.1 * np.eye(2); Q = np.eye(2)\n"
        "s = solve_are_details(A, R, Q, solution='antistabilizing')\n"
        "print(json.dumps({'residual': s.residual, 'cl': np.linalg.eigvals(A + R @ s.P).real.tolist()}))\n"
    )
    res = _run(fresh_venv, "python", "-c", code)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["residual"] < 1e-13 and min(out["cl"]) > 0


@pytest.mark.parametrize(
    ("cmd", "needs"),
    [(("lipschitz-ctl", "run", "megatorque", "--seconds", "1"), "needs ROS 2 Jazzy (no module named 'rclpy')"),
     (("lipschitz-ctl", "replay", "bags/none"), "needs the [ros] extra (no module named 'rosbags')"),
     (("lipschitz-ctl", "design", "large-scale-lmi"), "needs the [lmi] extra (no module named 'cvxpy')"),
     (("plant",), "needs ROS 2 Jazzy (no module named 'rclpy')"),
     (("recorder",), "needs ROS 2 Jazzy (no module named 'rclpy')")],
)
def test_what_needs_ros_says_so_in_one_line(fresh_venv: Path, cmd: tuple[str, ...], needs: str) -> None:
    res = _run(fresh_venv, *cmd)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip() and "%" not in line]  # no progress bars
    assert len(lines) == 1 and needs in lines[0], res.stderr
