#!/usr/bin/env bash
# The README's test command: installs what is missing (Debian packages), builds with the default
# preset (warnings as errors) and runs the whole GoogleTest suite through ctest, the SocketCAN
# tests and the kernel-vcan bench among them (in the qemu VM where this kernel has no CAN), then
# the aarch64 ECU build and its tests under qemu-user.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
bash tools/vm/run.sh --fetch   # the VM's kernel, once (cached outside the repository)
cmake --preset default
cmake --build --preset default -j "$(nproc)"
ctest --preset default -j "$(nproc)"
# The aarch64 ECU build: its unit tests and the replay regression tests under qemu-user.
cmake --preset aarch64
cmake --build --preset aarch64 -j "$(nproc)"
ctest --preset aarch64 -j "$(nproc)"
