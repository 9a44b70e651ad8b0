#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, runs the in-process lockstep
# simulation of every scenario given (default: scenarios/hold_pose.toml), prints each summary,
# and writes per-sample CSV, JSON summaries and PNG figures under out/.
# (The bench over the CAN bus replaces the in-process runner when the bus issue lands.)
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ${1:-} == -h || ${1:-} == --help ]]; then
  echo "usage: tools/bench.sh [scenario.toml ...]   (results in out/<scenario>/)"
  exit 0
fi
bash tools/setup.sh
cmake --preset default >/dev/null
cmake --build --preset default -j "$(nproc)" --target excavator_sim
scenarios=("$@")
((${#scenarios[@]})) || scenarios=(scenarios/hold_pose.toml)
for s in "${scenarios[@]}"; do
  name=$(basename "$s" .toml)
  ./build/default/tools/excavator_sim --scenario "$s" --output "out/$name"
  /usr/bin/python3 tools/plot_run.py "out/$name/$name.csv" --output "out/$name"
done
