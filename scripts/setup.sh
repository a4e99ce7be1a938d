#!/usr/bin/env bash
# Installs every build and test dependency of the motion-capture station from
# Debian packages. Idempotent: packages already present are left alone, and
# nothing is downloaded when everything is installed.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  clang-14 libclang-rt-14-dev libfuzzer-14-dev  # fuzzers (libFuzzer) and sanitizers
  clang-format-14        # scripts/check-format.sh
  libeigen3-dev          # linear algebra
  libopencv-dev          # image processing, chessboard calibration
  libopencv-contrib-dev  # ArUco / ChArUco boards (intrinsic calibration)
  libceres-dev           # bundle adjustment
  libusb-1.0-0-dev       # PS3 Eye driver
  linux-libc-dev         # V4L2 headers (linux/videodev2.h)
  umockdev libumockdev-dev v4l-utils  # driver tests on emulated devices (no V4L2/USB in the kernel); v4l2-ctl cross-checks them
  libgtest-dev libgmock-dev  # tests
  libbenchmark-dev       # benchmarks
  libsqlite3-dev         # motion database
  libcli11-dev           # command-line parsing
  libyaml-cpp-dev        # rig and configuration files
  nlohmann-json3-dev     # --json output
  libfmt-dev             # text formatting
  stress-ng              # scripts/test-under-load.sh: the suite beside a busy machine
  libcivetweb-dev        # the live console's HTTP and WebSocket server
  liblo-dev liblo-tools  # the OSC stream output (liblo), and oscdump for its client test
  cppzmq-dev libzmq3-dev python3-zmq  # the ZeroMQ stream output, and pyzmq for its client test
  chromium               # the live console's browser tests (headless, driven by puppeteer-core)
  fonts-liberation libgl1-mesa-dri  # chromium's recommends that its headless WebGL and text use
  nodejs                 # the console page's tests; npm installs three.js from the lockfile
)

missing=()
for p in "${packages[@]}"; do
  # dpkg-query prints "install ok installed" only for fully installed packages.
  if [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" != "install ok installed" ]; then
    missing+=("$p")
  fi
done

# npm comes with NodeSource's nodejs; Debian's nodejs needs its own package.
if ! command -v npm >/dev/null 2>&1; then missing+=(npm); fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed"
else
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then sudo_cmd=(sudo); else
      echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1
    fi
  fi
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# The live console's page: three.js (and puppeteer-core for its tests) at
# the versions package-lock.json pins. npm leaves its own copy of the lock
# in node_modules; when that matches, nothing is fetched again.
live_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/apps/live"
if ! cmp -s "$live_dir/package-lock.json" "$live_dir/node_modules/.mocap-lock.json" 2>/dev/null; then
  echo "setup: npm ci (apps/live)"
  (cd "$live_dir" && PUPPETEER_SKIP_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
  cp "$live_dir/package-lock.json" "$live_dir/node_modules/.mocap-lock.json"
else
  echo "setup: apps/live node modules match package-lock.json"
fi
echo "setup: done"
