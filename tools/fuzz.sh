#!/usr/bin/env bash
# Builds the libFuzzer targets with clang++-14 (ASan + UBSan, build/fuzz) and runs them for a
# bounded time. Inputs that crash a target are copied into its seed corpus (tests/fuzz/
# corpus_<target>/), where the g++ ctest replays them on every build (regression).
#   bash tools/fuzz.sh [TARGET] [SECONDS] [-- extra libFuzzer flags]
#   TARGET: candump_log (default), frame_codec, dbc, machine_params, scenario, devices, or all (every
#   target, SECONDS each, one after the other); SECONDS: 60 (default).
#   Exit 0: nothing found; 1: a crash (or the build failed); 2: bad arguments.
# Each run starts from the seed corpus, the project's live config files (the DBC, the machine
# file, the scenarios: copied in, so the fuzzer follows them as they change) and what earlier
# runs found (build/fuzz/corpus_<target>/).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
all_targets=(candump_log frame_codec dbc machine_params scenario devices)
target=${1:-candump_log}
seconds=${2:-60}
shift $(( $# >= 2 ? 2 : $# ))
[[ ${1:-} == "--" ]] && shift

# corpus directory, dictionary, live seeds and -max_len per target
target_info() {
  live=()
  max_len=8192
  case $1 in
    candump_log) corpus_name=corpus_candump; dict=candump.dict ;;
    frame_codec) corpus_name=corpus_frame_codec; dict=frame_codec.dict; max_len=2048 ;;
    dbc) corpus_name=corpus_dbc; dict=dbc.dict; live=("$root"/config/excavator.dbc); max_len=16384 ;;
    machine_params) corpus_name=corpus_machine_params; dict=toml.dict; live=("$root"/config/machine.toml); max_len=16384 ;;
    scenario) corpus_name=corpus_scenario; dict=toml.dict; live=("$root"/scenarios/*.toml) ;;
    devices) corpus_name=corpus_devices; dict=; max_len=4096 ;;
    *) return 1 ;;
  esac
}

if [[ $target == all ]]; then
  targets=("${all_targets[@]}")
elif target_info "$target"; then
  targets=("$target")
else
  echo "fuzz.sh: unknown target '$target' (known: ${all_targets[*]}, all)" >&2
  exit 2
fi
[[ $seconds =~ ^[0-9]+$ && $seconds -gt 0 ]] || { echo "fuzz.sh: SECONDS must be a positive integer, not '$seconds'" >&2; exit 2; }
command -v clang++-14 >/dev/null || { echo "fuzz.sh: clang++-14 missing: install the Debian packages clang-14 libclang-rt-14-dev (bash tools/setup.sh)" >&2; exit 1; }

build=$root/build/fuzz
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DEXC_FUZZ=ON -DEXC_BUILD_PLANT=OFF -DEXC_VM_TESTS=OFF -DEXC_WERROR=ON >"$build.configure.log" 2>&1 \
  || { cat "$build.configure.log"; exit 1; }
cmake --build "$build" -j2 --target "${targets[@]/#/fuzz_}" || { echo "fuzz.sh: the build failed" >&2; exit 1; }

# Runs one target; returns 1 if it found something.
run_target() {
  local t=$1
  shift
  target_info "$t"
  local seeds=$root/tests/fuzz/$corpus_name
  local work=$build/corpus_$t            # grows with what libFuzzer finds; seeds stay as they are
  local artifacts=$build/artifacts_$t/
  mkdir -p "$work" "$artifacts"
  rm -f "$artifacts"/crash-* "$artifacts"/leak-* "$artifacts"/timeout-* "$artifacts"/oom-*
  local f
  for f in "${live[@]}"; do cp "$f" "$work/live_$(basename "$f")"; done
  local log=$build/fuzz_$t.log
  echo "fuzz.sh: running fuzz_$t for ${seconds} s (log: $log)"
  set +e
  local dict_arg=()
  [[ -n $dict ]] && dict_arg=(-dict="$root/tests/fuzz/$dict")
  (cd "$build" && "$build/bin/fuzz_$t" "$work" "$seeds" "${dict_arg[@]}" -max_total_time="$seconds" \
    -max_len="$max_len" -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$artifacts" -print_final_stats=1 "$@") >"$log" 2>&1
  local rc=$?
  set -e
  grep -E "^stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)" "$log" || tail -20 "$log"
  echo "fuzz.sh: corpus $(ls "$work" | wc -l) inputs in $work"
  local found=0
  for f in "$artifacts"/crash-* "$artifacts"/leak-* "$artifacts"/timeout-* "$artifacts"/oom-*; do
    [[ -e $f ]] || continue
    found=1
    cp "$f" "$seeds/$(basename "$f")"
    echo "fuzz.sh: FOUND $(basename "$f") in fuzz_$t, kept as a regression input in tests/fuzz/$corpus_name/"
  done
  if ((found)); then
    grep -E -A12 "ERROR|invariant broken|runtime error" "$log" | head -40
    return 1
  fi
  if ((rc != 0)); then
    echo "fuzz.sh: fuzz_$t exited $rc without an artifact"; tail -30 "$log"; return 1
  fi
  echo "fuzz.sh: fuzz_$t: nothing found in ${seconds} s"
}

failed=()
for t in "${targets[@]}"; do
  run_target "$t" "$@" || failed+=("$t")
done
if ((${#targets[@]} > 1)); then
  if ((${#failed[@]})); then
    echo "fuzz.sh: found something in: ${failed[*]} (of ${targets[*]}, ${seconds} s each)"
  else
    echo "fuzz.sh: nothing found in ${targets[*]} (${seconds} s each)"
  fi
fi
((${#failed[@]} == 0))
