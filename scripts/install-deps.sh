#!/usr/bin/env bash
# Installs the Debian packages segcat needs to build, test and run. Idempotent: does nothing when all
# are present. Needs root (or sudo) only when something is missing. `install-deps.sh fuzz` adds what
# `make fuzz` needs.
set -euo pipefail
packages=(
  build-essential cmake pkg-config git
  libopencv-dev libopencv-contrib-dev   # core, imgproc, imgcodecs, videoio (FFmpeg: --video), highgui,
                                        # rgbd, ximgproc (benchmark peer)
  libdeflate-dev                        # the frame PNGs' encoder
  libpng-dev libjpeg-dev                # PNG and JPEG decoding (src/io/image_codec.cpp)
  libeigen3-dev libpcl-dev              # PCD input, OpenNI2 grabber, benchmark peer
  libopenni2-dev                        # live cameras
  librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev libtf2-msgs-dev  # ROS 1 bags
  libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  xvfb xdotool                          # the interactive-selection test
  jq                                    # scripts/eval_persistence.sh (make bench tables)
  python3-dev pybind11-dev python3-numpy python3-pytest  # the Python module (python/)
  python3-opencv                        # scripts/sheet_segments.py (docs/detection.md, Paper)
)
if [ "${1:-}" = fuzz ]; then  # make fuzz only: clang++-14 with libFuzzer, ASan, UBSan
  packages+=(clang-14 libclang-rt-14-dev)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO=sudo
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
