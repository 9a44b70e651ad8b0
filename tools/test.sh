#!/usr/bin/env bash
# The README's test command: installs what is missing (Debian packages), builds with the default
# preset (warnings as errors) and runs the whole GoogleTest suite through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
cmake --preset default
cmake --build --preset default -j "$(nproc)"
ctest --preset default -j "$(nproc)"
