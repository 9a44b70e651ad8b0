#!/usr/bin/env bash
# The benchmark suite: every performance number of the project, measured side by side in one
# run on this machine, written to BENCHMARKS.md (with the machine and how to reproduce).
#   function level  Google Benchmark (benchmark_firmware, repetitions: medians), per-period quantiles
#                   (cycle_quantiles), the same law in dynamic Eigen beside the fixed-size one
#   loop timing     our 1 kHz loop's wake-up latency beside cyclictest (same interval, clock,
#                   absolute timers, CPU and priority), missed deadlines
#   syscalls, heap  strace of the running controller (per thread), the allocation test
#   end to end      encoder frame on the bus -> valve frame on the bus (UDP bus; kernel vcan in the VM),
#                   beside a bare UDP ping-pong between two processes (the transport's floor)
#   plant           real-time factor alone and in the lockstep bench; the real-time plant's catch-up
#   bus, replay     DBC bus load; seconds to replay a 60 s log
#   memory          peak RSS of controller and plant; the controller's RSS over a long run
#   history         a full run appends its key figures (commit, date, machine) to
#                   docs/benchmarks/history.csv and plots the history (docs/benchmarks/history.png)
# usage: tools/benchmarks/run.sh [--quick] [--no-vm] [--output FILE]
#   --quick   seconds instead of minutes per item (CI runs this so that nothing rots; its numbers
#             are not the ones to quote); default output out/benchmarks/BENCHMARKS.quick.md
#   --no-vm   skip the kernel-vcan latency in the qemu VM (about 40 s)
#   --output  where the report goes (default: BENCHMARKS.md, or the quick one with --quick)
set -euo pipefail
cd "$(dirname "$0")/../.."
quick=0 vm=1 output=
while (($#)); do
  case $1 in
    -h | --help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --quick) quick=1 ;;
    --no-vm) vm=0 ;;
    --output) output=${2:?--output needs a file}; shift ;;
    *) echo "run.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
[[ -n $output ]] || output=$( ((quick)) && echo out/benchmarks/BENCHMARKS.quick.md || echo BENCHMARKS.md)
if [[ -z ${EXC_BENCHMARKS_BUILT:-} ]]; then
  bash tools/setup.sh
  cmake --preset default >/dev/null
  cmake --build --preset default -j "$(nproc)" --target benchmark_firmware cycle_quantiles excavator_bench \
    excavator_controller excavator_plant udp_bus_hub busload canrecord excavator_replay excavator_sim \
    test_loop_no_allocation udp_pingpong
fi
bin=${EXC_BENCHMARKS_BIN:-build/default/bin}   # ctest points these at its own build and a folder of its own
raw=${EXC_BENCHMARKS_RAW:-out/benchmarks/raw}
rm -rf "$raw" && mkdir -p "$raw"
say() { echo "[$(date +%H:%M:%S)] $*" >&2; }
if ((quick)); then
  reps=1 min_time=0.01 cycles=20000 chunks=1 chunk_s=3 strace_s=2 e2e_s=2 rss_s=10 replay_runs=1 round_trips=2000
else
  reps=10 min_time=0.2 cycles=1000000 chunks=6 chunk_s=10 strace_s=10 e2e_s=10 rss_s=600 replay_runs=5 round_trips=100000
fi
cpus=$(nproc)
rt_cpu=$((cpus - 1))
port=29750

# ---- machine ----
{
  echo "cpu=$(lscpu | sed -n 's/^Model name: *//p' | head -1)"
  echo "cpus=$cpus"
  echo "kernel=$(uname -r)"
  echo "os=$(. /etc/os-release && echo "$PRETTY_NAME")"
  echo "compiler=$(c++ --version | head -1)"
  echo "build=$(sed -n 's/^CMAKE_BUILD_TYPE:STRING=//p' "$bin/../CMakeCache.txt" 2>/dev/null)"
  echo "commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet 2>/dev/null || echo ' (with local changes)')"
  echo "date=$(date -u '+%Y-%m-%d %H:%M UTC')"
  echo "quick=$quick"
} >"$raw/machine.txt"

# ---- function level ----
say "Google Benchmark: $reps repetition(s) of each"
"$bin/benchmark_firmware" --benchmark_repetitions="$reps" --benchmark_min_time="$min_time" \
  --benchmark_out="$raw/gbench.json" --benchmark_out_format=json >/dev/null
say "whole period, one by one: $cycles periods (plain, then SCHED_FIFO on CPU $rt_cpu)"
"$bin/cycle_quantiles" --cycles "$cycles" >"$raw/cycle_quantiles.json"
if chrt -f 80 true 2>/dev/null; then
  chrt -f 80 taskset -c "$rt_cpu" "$bin/cycle_quantiles" --cycles "$cycles" >"$raw/cycle_quantiles_rt.json"
fi
if perf stat -e task-clock true >/dev/null 2>&1; then
  say "profile of the whole period (perf)"
  perf record -q -o "$raw/perf.data" "$bin/cycle_quantiles" --cycles "$cycles" >/dev/null 2>&1 || true
  perf report -i "$raw/perf.data" --no-children --stdio 2>/dev/null | grep -E '^ +[0-9]' | head -15 >"$raw/perf_top.txt" || true
  rm -f "$raw/perf.data"
fi

# ---- loop timing: cyclictest and our loop, same interval, CPU, priority, absolute clock_nanosleep ----
# In alternating chunks, so that both see the same spells of a noisy machine.
hub() { "$bin/udp_bus_hub" --listen "127.0.0.1:$1" >/dev/null 2>&1 & echo $!; }
h=$(hub $port)
for ((k = 1; k <= chunks; k++)); do
  say "loop timing, chunk $k of $chunks: cyclictest $chunk_s s, then our controller loop (disarmed, no plant) $chunk_s s"
  cyclictest -m -p 80 -a "$rt_cpu" -t1 -i 1000 -D "$chunk_s" -q -h 2000 --json="$raw/cyclictest_$k.json" \
    >"$raw/cyclictest_$k.txt" 2>&1 || { echo "cyclictest failed ($?): see $raw/cyclictest_$k.txt" >&2; rm -f "$raw/cyclictest_$k.json"; }
  "$bin/excavator_controller" --case 1 --bus "udp:127.0.0.1:$port" --mode realtime --duration "$chunk_s" \
    --rt-priority 80 --cpu "$rt_cpu" --summary-json "$raw/loop_$k.json" --quiet >"$raw/loop_$k.txt" 2>&1
done
kill "$h" 2>/dev/null || true

# ---- syscalls of the running controller, per thread ----
say "strace of the controller loop, $strace_s s"
h=$(hub $((port + 1)))
"$bin/excavator_controller" --case 1 --bus "udp:127.0.0.1:$((port + 1))" --mode realtime \
  --duration $((2 * strace_s + 3)) --quiet >/dev/null 2>&1 &  # both straces while it runs, not its exit
c=$!
sleep 1
timeout -s INT "$strace_s" strace -f -qq -y -p "$c" -o "$raw/strace.txt" 2>/dev/null || true
timeout -s INT "$strace_s" strace -c -f -p "$c" -o "$raw/strace_c.txt" 2>/dev/null || true
wait "$c" || true
kill "$h" 2>/dev/null || true
say "allocation counter (test_loop_no_allocation)"
"$bin/test_loop_no_allocation" >"$raw/no_allocation.txt" 2>&1 || echo "FAILED" >>"$raw/no_allocation.txt"

# ---- end to end on the UDP bus, and the real-time plant ----
e2e() {  # <bus> <out prefix>: a real-time bench run with canrecord on the bus
  local bus=$1 out=$2
  "$bin/canrecord" --bus "$bus" -o "$out.log" --duration $((e2e_s + 6)) >"$out.canrecord.txt" 2>&1 &
  local r=$!
  sleep 0.5
  "$bin/excavator_bench" --case 1 --controller proposed --mode realtime --bus "$bus" --duration "$e2e_s" \
    --output "$out.bench" --quiet >"$out.bench.txt" 2>&1 || true
  kill -INT "$r" 2>/dev/null || true
  wait "$r" 2>/dev/null || true
}
say "end to end on the UDP bus, real time, $e2e_s s; then a bare UDP ping-pong, $round_trips round trips"
e2e "udp:127.0.0.1:$((port + 2))" "$raw/e2e_udp"
"$bin/udp_pingpong" --round-trips "$round_trips" >"$raw/pingpong.json"
if ((vm)) && ! ((quick)); then
  say "end to end on kernel vcan0 in the qemu VM (emulated), $e2e_s s"
  bash tools/vm/run.sh --timeout 600 --writable "$raw" -- bash -c "$(declare -f e2e); bin=$bin e2e_s=$e2e_s e2e socketcan:vcan0 $raw/e2e_vcan" \
    >"$raw/e2e_vcan.vm.txt" 2>&1 || true
fi

# ---- plant and bench throughput ----
say "lockstep bench, Case 1 (10 s simulated)"
"$bin/excavator_bench" --case 1 --controller proposed --mode lockstep --bus "udp:127.0.0.1:$((port + 3))" \
  --output "$raw/lockstep" >"$raw/lockstep.txt" 2>&1  # not --quiet: the hub's and the nodes' counts
"$bin/excavator_sim" --case 1 --controller proposed --output "$raw/inprocess" --quiet >"$raw/inprocess.txt" 2>&1

# ---- bus load, replay ----
"$bin/busload" >"$raw/busload.txt"
say "replay of a 60 s log ($replay_runs run(s))"
bash tools/benchmarks/replay_speed.sh --bin "$bin" --runs "$replay_runs" >"$raw/replay.txt" 2>&1 || true

# ---- memory: RSS of both processes over a long real-time run ----
say "RSS of controller and plant over $rss_s s of real time"
"$bin/excavator_bench" --case 1 --controller proposed --mode realtime --bus "udp:127.0.0.1:$((port + 4))" \
  --duration "$rss_s" --output "$raw/rss.bench" --quiet >"$raw/rss.bench.txt" 2>&1 &
b=$!
/usr/bin/python3 tools/benchmarks/rss_sampler.py --until-exit "$b" --interval 1 >"$raw/rss.json"
wait "$b" || true

say "writing $output"
mkdir -p "$(dirname "$output")"
# The history: a full run's figures go to the committed CSV; a quick run's to a file beside its
# raw folder (its numbers are not to be quoted, but the code path runs).
history=docs/benchmarks/history.csv
((quick)) && history=$raw/../history.quick.csv
/usr/bin/python3 tools/benchmarks/report.py --raw "$raw" --output "$output" --history "$history"
echo "wrote $output (raw measurements: $raw/; history: $history)"
