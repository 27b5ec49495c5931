#!/usr/bin/env bash
# Installs everything vinenav needs on Debian 12 with Python 3.11: system packages
# (Mesa for MuJoCo's CPU rendering, ROS 1 from Debian) and the .venv at the repo root.
# Idempotent: a second run only checks that nothing changed.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

APT_PACKAGES=(
  libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6   # MuJoCo offscreen rendering on the CPU
  python3-rospy python3-rosmaster python3-sensor-msgs python3-geometry-msgs python3-std-msgs python3-diagnostic-msgs python3-std-srvs python3-nav-msgs  # ROS 1
  libusb-1.0-0                                       # pyrealsense2
  python3-venv util-linux iproute2
)

need_apt=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need_apt+=("$p")
done
if [ ${#need_apt[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "[install] apt: ${need_apt[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
fi

PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null || PY=python3
if [ ! -x .venv/bin/python ]; then
  echo "[install] creating .venv with $($PY --version)"
  "$PY" -m venv .venv
  .venv/bin/pip install -q -U pip setuptools wheel
fi

# Reinstall only when the dependency list changed.
stamp=.venv/.vinenav-installed
want=$(sha256sum pyproject.toml scripts/install.sh | sha256sum | cut -c1-16)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "[install] pip: vinenav with extras (torch from this machine's disk, about 2 minutes)"
  .venv/bin/pip install -q -e ".[train,sim,io,ros,realsense,dev]"
  echo "$want" > "$stamp"
fi
# colcon, for the test that builds the ROS 2 package (tests/ros/test_package.py): pure-Python
# wheels in their own folder, used with .venv's interpreter on PYTHONPATH (colcon-core pins
# setuptools<80 and brings pytest plugins, which .venv must not get).
if [ ! -d .colcon/colcon_ros ]; then
  echo "[install] colcon into .colcon/"
  .venv/bin/pip install -q --no-deps --target .colcon colcon-core==0.21.3 colcon-ros==0.5.0 \
    colcon-python-setup-py==0.2.9 colcon-cmake==0.2.30 colcon-pkg-config==0.1.0 \
    colcon-recursive-crawl==0.2.3 colcon-library-path==0.2.1 catkin-pkg==1.1.1 \
    distlib==0.4.5 docutils==0.23.1 || echo "[install] warning: colcon not installed (the colcon test will skip)"
fi
# Separate environment for ROS 1 (Debian's rospy only loads on the system CPython 3.11,
# and its sensor_msgs would clash with ROS 2's in .venv).
if [ -x /usr/bin/python3 ] && /usr/bin/python3 -c 'import rospy' 2>/dev/null; then
  if [ ! -x .venv-ros1/bin/python ]; then
    echo "[install] creating .venv-ros1 (system site packages for rospy)"
    /usr/bin/python3 -m venv --system-site-packages .venv-ros1
  fi
  stamp1=.venv-ros1/.vinenav-installed
  if [ "$(cat "$stamp1" 2>/dev/null)" != "$want" ]; then
    .venv-ros1/bin/pip install -q -e ".[runtime]" onnx==1.23.2 pytest==9.2.0 hypothesis==6.170.15
    echo "$want" > "$stamp1"
  fi
fi
echo "[install] ready: $ROOT/.venv"
