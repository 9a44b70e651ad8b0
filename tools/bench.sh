#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, and runs the in-process lockstep
# simulation. With no arguments: the paper's comparison (Case 1 and Case 2, each with the
# proposed controller, SMOC and ESOC: six 10 s runs through the MuJoCo + hydraulics plant), then
# the figures and the results table (out/report/), and the foundation's hold_pose scenario.
# With scenario files as arguments: just those, each to out/<scenario>/ with its figure.
# (The bench over the CAN bus replaces the in-process runner when the bus issue lands.)
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ${1:-} == -h || ${1:-} == --help ]]; then
  cat <<'USAGE'
usage: tools/bench.sh                 the paper's six runs -> out/runs/, figures + results.md -> out/report/
       tools/bench.sh FILE.toml ...   the given scenarios -> out/<scenario>/ (CSV, JSON, PNG)
USAGE
  exit 0
fi
bash tools/setup.sh
cmake --preset default >/dev/null
cmake --build --preset default -j "$(nproc)" --target excavator_sim
sim=./build/default/tools/excavator_sim

if (($#)); then
  for s in "$@"; do
    name=$(basename "$s" .toml)
    "$sim" --scenario "$s" --output "out/$name"
    /usr/bin/python3 tools/plot_run.py "out/$name/$name.csv" --output "out/$name"
  done
  exit 0
fi

for c in 1 2; do
  for k in proposed smoc esoc; do
    "$sim" --case "$c" --controller "$k" --output out/runs
  done
done
/usr/bin/python3 tools/report.py --runs out/runs --output out/report
"$sim" --scenario scenarios/hold_pose.toml --output out/hold_pose --quiet >/dev/null
/usr/bin/python3 tools/plot_run.py out/hold_pose/hold_pose.csv --output out/hold_pose
echo "results: out/report/results.md, figures: out/report/*.png"
