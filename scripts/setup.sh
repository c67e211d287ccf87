#!/usr/bin/env bash
# Installs the Debian 12 packages that facework's build, tests and demo need.
# Only missing packages are installed; when everything is present this takes well under a second.
# Usage: scripts/setup.sh [--print]   (--print lists the packages and exits)
set -euo pipefail

# Each package, and why facework needs it (README.md repeats this table).
PACKAGES=(
  build-essential       # C++17 compiler and make
  cmake                 # build system (3.25 on Debian 12)
  ninja-build           # fast parallel builds
  pkg-config            # locating some libraries
  libeigen3-dev         # linear algebra everywhere
  libceres-dev          # bundle adjustment, model fitting
  libopencv-dev         # images, video I/O, calibration, reference projections
  libopencv-contrib-dev # ChArUco boards (aruco module)
  nlohmann-json3-dev    # session.json and every JSON file
  libcli11-dev          # the facework command line
  libexpat1-dev         # XML parser for ELAN EAF label files
  libgtest-dev          # unit tests
  libgmock-dev          # unit tests (matchers)
  qtbase5-dev           # the GUI (widgets, QtTest)
  libvtk9-dev           # 3-D view in the GUI
  libvtk9-qt-dev        # VTK's Qt widget
  xvfb                  # GUI tests run headless under xvfb-run
  xauth                 # needed by xvfb-run
  praat                 # real peer: TextGrid interoperability tests
  sptk                  # real peer: SPTK mlpg for parameter generation tests
  opencv-doc            # real calibration images (stereo set) for calibration tests
  espeak-ng             # French speech for the virtual speaker's audio track
  libespeak-ng-dev      # its C API (phoneme events give the acoustic segmentation)
)

if [[ "${1:-}" == "--print" ]]; then
  printf '%s\n' "${PACKAGES[@]}"
  exit 0
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "setup: installing ${#missing[@]} missing package(s): ${missing[*]}" >&2
SUDO=""
if [[ "$(id -u)" != "0" ]]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done" >&2
