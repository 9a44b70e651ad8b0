#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, and runs the bench: the controller
# (excavator_controller) and the plant (excavator_plant) as two processes on a CAN bus (kernel
# vcan0 when it exists, else the userspace UDP bus; the bench says which), lockstep.
# With no arguments: the frame map's bus load, the paper's comparison (Case 1 and Case 2, each
# with the proposed controller, SMOC and ESOC: six 10 s runs through the MuJoCo + hydraulics
# plant), then the figures and the results table (out/report/), the trench pass, docs/results.md
# (rewritten from these runs), and the hold_pose scenario.
# With scenario files as arguments: just those, each to out/<scenario>/ with its figure.
# --vcan: the same on a kernel vcan0, in the qemu VM where this kernel has no CAN (tools/vm/run.sh).
# Environment: BENCH_BUS (default auto: socketcan:vcan0 or udp), BENCH_MODE (lockstep | realtime).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ${1:-} == -h || ${1:-} == --help ]]; then
  cat <<'USAGE'
usage: tools/bench.sh [--vcan]                 the paper's six runs -> out/runs/, figures + results.md -> out/report/;
                                              the trench pass (curved contour, both task frames) -> out/trench/,
                                              figures + trench_pass.md -> out/report/; docs/results.md rewritten
                                              from these runs (tools/report/results_doc.py)
       tools/bench.sh [--vcan] FILE.toml ...    the given scenarios -> out/<scenario>/ (CSV, JSON, PNG)

  --vcan   on a kernel vcan0: natively where this kernel has CAN, else in the qemu VM with
           Debian's kernel (tools/vm/run.sh; about 25 s a run under emulation). Builds here first.
USAGE
  exit 0
fi
vcan=0
if [[ ${1:-} == --vcan ]]; then
  vcan=1
  shift
fi
if [[ -z ${EXC_BENCH_BUILT:-} ]]; then
  bash tools/setup.sh
  cmake --preset default >/dev/null
  cmake --build --preset default -j "$(nproc)" --target excavator_bench excavator_controller excavator_plant \
    udp_bus_hub busload
fi
if ((vcan)); then
  # The same script again on the kernel bus, without the build (it is done, and slow under TCG).
  exec bash tools/vm/run.sh --timeout 3600 --env EXC_BENCH_BUILT=1 --env BENCH_BUS=socketcan:vcan0 \
    --env BENCH_MODE="${BENCH_MODE:-lockstep}" -- bash tools/bench.sh "$@"
fi
bin=./build/default/bin
bench() { "$bin/excavator_bench" --bus "${BENCH_BUS:-auto}" --mode "${BENCH_MODE:-lockstep}" --quiet "$@"; }

if (($#)); then
  for s in "$@"; do
    name=$(basename "$s" .toml)
    bench --scenario "$s" --output "out/$name"
    /usr/bin/python3 tools/report/plot_run.py "out/$name/$name.csv" --output "out/$name"
  done
  exit 0
fi

"$bin/busload" | tail -4
for c in 1 2; do
  for k in proposed smoc esoc; do
    bench --case "$c" --controller "$k" --output out/runs
  done
done
/usr/bin/python3 tools/report/report.py --runs out/runs --output out/report
# Beyond the paper: the trench pass (a curved contour, soil), moving task frame vs switched.
for k in proposed smoc esoc; do
  for f in moving switched; do
    bench --scenario scenarios/trench_pass.toml --controller "$k" --task-frame "$f" --output out/trench
  done
done
/usr/bin/python3 tools/report/report_trench.py --runs out/trench --output out/report
# docs/results.md is these runs' figures in the words of tools/report/results.md.in.
/usr/bin/python3 tools/report/results_doc.py --runs out/runs --trench out/trench --output docs/results.md
bench --scenario scenarios/hold_pose.toml --output out/hold_pose >/dev/null
/usr/bin/python3 tools/report/plot_run.py out/hold_pose/hold_pose.csv --output out/hold_pose
echo "results: out/report/results.md and out/report/trench_pass.md, figures: out/report/*.png;"
echo "docs/results.md rewritten from these runs (git diff docs/results.md shows what changed)"
