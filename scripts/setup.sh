#!/usr/bin/env bash
# Idempotent set-up on a fresh machine with only Python 3.11 and PyPI:
#   .venv with pinned dependencies, the ROS 2 Jazzy wheels where rclpy is not
#   already importable (e.g. on a machine with /opt/ros/jazzy sourced it is),
#   an editable install of the package (.venv/bin/lipschitz-ctl), and the colcon
#   install layout (install/) so `ros2 run lipschitz_ctl <exe>` resolves.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
VENV=.venv

if [ ! -x "$VENV/bin/python" ]; then
    echo "[setup] creating $VENV with $("$PYTHON" --version)"
    # --system-site-packages lets a sourced /opt/ros/jazzy rclpy be seen.
    "$PYTHON" -m venv --system-site-packages "$VENV"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check -q)
"${PIP[@]}" install -r requirements.txt
if ! "$VENV/bin/python" -c "import rclpy, sensor_msgs.msg, std_msgs.msg, diagnostic_msgs.msg, rosgraph_msgs.msg" >/dev/null 2>&1; then
    echo "[setup] rclpy not importable: installing the ROS 2 Jazzy wheels"
    "${PIP[@]}" install -r requirements-ros.txt
fi
"${PIP[@]}" install --no-deps --no-build-isolation -e .
"$VENV/bin/python" -c "import rclpy, lipschitz_ctl" 

# colcon layout (what `ros2 run` uses). Keep colcon out of the venv and build dirs.
touch "$VENV/COLCON_IGNORE"
mkdir -p build log && touch build/COLCON_IGNORE log/COLCON_IGNORE
"$VENV/bin/colcon" --log-base log build --base-paths . --build-base build/colcon --install-base install \
    --event-handlers console_direct- >/dev/null
touch install/COLCON_IGNORE
echo "[setup] ok: $VENV/bin/lipschitz-ctl and install/lib/lipschitz_ctl/"
