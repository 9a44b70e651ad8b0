#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, and runs the bench: the controller
# (excavator_controller) and the plant (excavator_plant) as two processes on a CAN bus (kernel
# vcan0 when it exists, else the userspace UDP bus; the bench says which), lockstep.
# With no arguments: the frame map's bus load, the paper's comparison (Case 1 and Case 2, each
# with the proposed controller, SMOC and ESOC: six 10 s runs through the MuJoCo + hydraulics
# plant), then the robustness sweeps (sweeps/*.toml, in process, about 5 min on 2 cores; their
# runs.csv copied to docs/sweeps/, which the README and docs/robustness.md quote; BENCH_SWEEPS=0
# skips them), the figures and the results table (out/report/), the trench pass, docs/results.md
# (rewritten from these runs), and the hold_pose scenario.
# With scenario files as arguments: just those, each to out/<scenario>/ with its figure.
# --vcan: the same on a kernel vcan0, in the qemu VM where this kernel has no CAN (tools/vm/run.sh).
# Environment: BENCH_BUS (default auto: socketcan:vcan0 or udp), BENCH_MODE (lockstep | realtime),
# BENCH_SWEEPS (1 | 0), BENCH_VIEW (0 | 1: every bench run with its live view, docs/view.md),
# BENCH_JOBS (bench runs side by side in lockstep on the UDP bus; default: the CPUs).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ${1:-} == -h || ${1:-} == --help ]]; then
  cat <<'USAGE'
usage: tools/bench.sh [--vcan]                 the paper's six runs -> out/runs/, figures + results.md -> out/report/;
                                              the trench pass (curved contour, both task frames) -> out/trench/,
                                              figures + trench_pass.md -> out/report/; docs/results.md rewritten
                                              from these runs (tools/report/results_doc.py); the robustness
                                              sweeps (sweeps/*.toml, about 5 min) -> out/sweeps/, their runs.csv
                                              -> docs/sweeps/, tables + figures in out/report/results.md
       tools/bench.sh [--vcan] FILE.toml ...    the given scenarios -> out/<scenario>/ (CSV, JSON, PNG)

  --vcan   on a kernel vcan0: natively where this kernel has CAN, else in the qemu VM with
           Debian's kernel (tools/vm/run.sh; about 25 s a run under emulation). Builds here first;
           leaves out the sweeps (in process, they do not touch the bus).

Environment: BENCH_BUS (auto | socketcan:IF | udp), BENCH_MODE (lockstep | realtime),
BENCH_SWEEPS=0 (leave out the robustness sweeps), BENCH_VIEW=1 (each bench run with the live view
on http://127.0.0.1:8765/, BENCH_VIEW_PORT to change it: keep the page open, it follows run after run),
BENCH_JOBS=N (bench runs side by side, each on a UDP hub port of its own; default: one per CPU, in
lockstep on the UDP bus only: a kernel CAN bus, real time and the live view run one at a time).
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
  targets=(excavator_bench excavator_controller excavator_plant udp_bus_hub busload excavator_sim)
  [[ ${BENCH_VIEW:-0} == 1 ]] && targets+=(excavator_view)
  cmake --build --preset default -j "$(nproc)" --target "${targets[@]}"
fi
if ((vcan)); then
  # The same script again on the kernel bus, without the build (it is done, and slow under TCG)
  # and without the sweeps (in process: they do not touch the bus, and would take hours there).
  exec bash tools/vm/run.sh --timeout 3600 --env EXC_BENCH_BUILT=1 --env BENCH_BUS=socketcan:vcan0 --env BENCH_SWEEPS=0 \
    --env BENCH_MODE="${BENCH_MODE:-lockstep}" -- bash tools/bench.sh "$@"
fi
bin=./build/default/bin
view_args=()
if [[ ${BENCH_VIEW:-0} == 1 ]]; then
  view_args=(--view --view-listen "${BENCH_VIEW_PORT:-8765}")
  echo "bench.sh: the live view of each run: http://127.0.0.1:${BENCH_VIEW_PORT:-8765}/ (the page follows run after run)"
fi
bench() { "$bin/excavator_bench" --bus "${BENCH_BUS:-auto}" --mode "${BENCH_MODE:-lockstep}" --quiet "${view_args[@]}" "$@"; }

if (($#)); then
  for s in "$@"; do
    name=$(basename "$s" .toml)
    bench --scenario "$s" --output "out/$name"
    /usr/bin/python3 tools/report/plot_run.py "out/$name/$name.csv" --output "out/$name"
  done
  exit 0
fi

"$bin/busload" | tail -4
# The bench runs: the paper's six, the trench pass in both task frames (six), hold_pose. They are
# independent, so in lockstep on the UDP bus they run side by side, one per CPU, each bench on a
# hub port of its own (BENCH_JOBS to change how many). A kernel CAN bus is one bus for all, a
# real-time run needs the machine to itself, and the live view follows one bus: those run one
# after the other. Each run's output is printed whole, in order, when it has ended.
runs=()
for c in 1 2; do
  for k in proposed smoc esoc; do runs+=("--case $c --controller $k --output out/runs"); done
done
for k in proposed smoc esoc; do
  for f in moving switched; do runs+=("--scenario scenarios/trench_pass.toml --controller $k --task-frame $f --output out/trench"); done
done
runs+=("--scenario scenarios/hold_pose.toml --output out/hold_pose")
bus=${BENCH_BUS:-auto}
parallel_runs=1
if [[ ${BENCH_MODE:-lockstep} == lockstep && ${BENCH_VIEW:-0} != 1 ]] &&
  { [[ $bus == udp ]] || [[ $bus == auto && ! -e /sys/class/net/vcan0 ]]; }; then
  parallel_runs=${BENCH_JOBS:-$(nproc)}
fi
logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
t0=$(date +%s%N)
echo "bench.sh: ${#runs[@]} bench runs, $parallel_runs at a time"
for i in "${!runs[@]}"; do
  ((parallel_runs == 1)) || while (($(jobs -rp | wc -l) >= parallel_runs)); do wait -n || true; done
  run_bus=$bus
  ((parallel_runs == 1)) || run_bus=udp:127.0.0.1:$((29560 + i))
  # shellcheck disable=SC2086  # each entry is a list of options
  ( "$bin/excavator_bench" --bus "$run_bus" --mode "${BENCH_MODE:-lockstep}" --quiet "${view_args[@]}" ${runs[$i]} \
      >"$logs/$i.txt" 2>&1; echo $? >"$logs/$i.rc" ) &
  ((parallel_runs > 1)) || wait
done
wait
failed=0
for i in "${!runs[@]}"; do
  cat "$logs/$i.txt"
  rc=$(cat "$logs/$i.rc" 2>/dev/null || echo 1)
  if [[ $rc != 0 ]]; then
    echo "bench.sh: FAILED (exit $rc): excavator_bench ${runs[$i]}" >&2
    failed=1
  fi
done
((failed == 0)) || exit 1
ms=$((($(date +%s%N) - t0) / 1000000))
echo "bench.sh: ${#runs[@]} bench runs in $((ms / 1000)).$((ms % 1000 / 100)) s wall, $parallel_runs at a time"
# Robustness: the controllers on plants the firmware does not know (docs/robustness.md). Each
# sweep's runs.csv is kept as docs/sweeps/<sweep>.csv: the README's and docs/robustness.md's
# numbers are read from there (tests/sweep/robustness_claims.py checks them and reruns a sample).
sweeps=()
if [[ ${BENCH_SWEEPS:-1} != 0 ]]; then
  for s in hydraulics_pm20 hydraulics_pm20_observers payload_hydraulics_200 payload_hydraulics_200_adaptive; do
    rm -rf "out/sweeps/$s"  # fresh: a sweep resumes with the runs it has, which an older build made
    /usr/bin/python3 tools/sweep/excavator_sweep.py run "sweeps/$s.toml" -o "out/sweeps/$s" -j "$(nproc)"
    mkdir -p docs/sweeps
    cp "out/sweeps/$s/runs.csv" "docs/sweeps/$s.csv"
    cp "out/sweeps/$s/errors.png" "docs/sweeps/$s.png"
    sweeps+=("out/sweeps/$s")
  done
  /usr/bin/python3 tools/report/robustness_doc.py  # docs/robustness.md's tables from docs/sweeps/
fi
/usr/bin/python3 tools/report/report.py --runs out/runs --output out/report --sweeps "${sweeps[@]}"
# Beyond the paper: the trench pass (a curved contour, soil), moving task frame vs switched.
/usr/bin/python3 tools/report/report_trench.py --runs out/trench --output out/report
# docs/results.md is these runs' figures in the words of tools/report/results.md.in.
/usr/bin/python3 tools/report/results_doc.py --runs out/runs --trench out/trench --output docs/results.md
/usr/bin/python3 tools/report/plot_run.py out/hold_pose/hold_pose.csv --output out/hold_pose
echo "results: out/report/results.md and out/report/trench_pass.md, figures: out/report/*.png;"
echo "docs/results.md rewritten from these runs (git diff docs/results.md shows what changed)"
if ((${#sweeps[@]})); then
  echo "docs/sweeps/*.csv and docs/robustness.md's tables rewritten from the sweeps (git diff shows what changed)"
fi
