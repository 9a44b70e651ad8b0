#!/usr/bin/env bash
# The README's test command: installs what is missing (Debian packages), builds with the default
# preset (warnings as errors) and runs the whole GoogleTest suite through ctest, the SocketCAN
# tests and the kernel-vcan bench among them (in the qemu VM where this kernel has no CAN).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
bash tools/vm/run.sh --fetch   # the VM's kernel, once (cached outside the repository)
cmake --preset default
cmake --build --preset default -j "$(nproc)"
ctest --preset default -j "$(nproc)"
