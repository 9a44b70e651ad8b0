#!/usr/bin/env bash
# Installs the project's build and run dependencies from Debian's archive, only when missing, and
# the browser tests' driver (puppeteer-core) from the npm registry into tests/view/node_modules.
# Idempotent: a second run does nothing but check. Both README commands call it.
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libeigen3-dev          # Eigen 3.4 (firmware and model)
  libmujoco-dev          # plant multibody dynamics
  libqhull-dev           # named by Debian's MuJoCo CMake config (libqhull_r include dir)
  libtomlplusplus-dev    # machine parameter file
  libcli11-dev           # command lines
  nlohmann-json3-dev     # the programs' JSON summaries
  libgtest-dev libgmock-dev googletest
  libbenchmark-dev
  python3 python3-matplotlib python3-numpy   # report figures
  python3-canmatrix      # independent DBC reader: the codec is checked against it
  qemu-system-x86 busybox-static iproute2   # the VM with Debian's kernel and vcan (tools/vm/run.sh)
  python3-can can-utils tshark   # interop: our candump logs and pcaps read by python-can, log2asc, tshark
  clang-14 libclang-rt-14-dev    # libFuzzer build of the log parser (tools/fuzz.sh)
  strace                         # the black box's writes happen off the loop thread (a test)
  dpkg-dev systemd               # the package_ tests: dpkg-shlibdeps for cpack's .deb, systemd-analyze verify
  g++-aarch64-linux-gnu qemu-user-static   # the aarch64 ECU build and its tests under emulation
  rt-tests linux-perf            # cyclictest beside our loop, and the profile, in tools/benchmarks/run.sh
  parallel                       # the sweep's manifest runs under GNU parallel (tests/sweep)
  libcpp-httplib-dev libjs-dygraphs   # the live view's HTTP server and its charts (tools/view)
  chromium                       # the live view's tests in a real browser (tests/view, headless)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
# Node.js drives the browser tests (puppeteer-core from npm); a machine may have its own.
command -v node >/dev/null && command -v npm >/dev/null || missing+=(nodejs npm)

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#packages[@]} packages present"
else
  echo "setup: installing ${missing[*]}"
  if [[ $(id -u) -ne 0 ]]; then
    SUDO=sudo
  else
    SUDO=
  fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "setup: done"
fi

# The browser tests' driver, from the npm registry at the version the lock file names.
view_tests=$(cd "$(dirname "$0")/../tests/view" && pwd)
if ! cmp -s "$view_tests/package-lock.json" "$view_tests/node_modules/.installed-lock.json"; then
  echo "setup: npm ci in tests/view (puppeteer-core for the browser tests)"
  (cd "$view_tests" && npm ci --no-audit --no-fund --loglevel=error &&
    cp package-lock.json node_modules/.installed-lock.json)
fi
