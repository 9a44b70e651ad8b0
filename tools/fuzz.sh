#!/usr/bin/env bash
# Builds a libFuzzer target with clang++-14 (ASan + UBSan, build/fuzz) and runs it for a
# bounded time. Inputs that crash it are copied into the target's seed corpus (tests/fuzz/
# corpus_<target>/), where the g++ ctest replays them on every build (regression).
#   bash tools/fuzz.sh [TARGET] [SECONDS] [-- extra libFuzzer flags]
#   TARGET: candump_log (default); SECONDS: 60 (default). Exit 0: nothing found; 1: a crash.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
target=${1:-candump_log}
seconds=${2:-60}
shift $(( $# >= 2 ? 2 : $# ))
[[ ${1:-} == "--" ]] && shift
case $target in
  candump_log) corpus_name=corpus_candump; dict=$root/tests/fuzz/candump.dict ;;
  *) echo "fuzz.sh: unknown target '$target' (known: candump_log)" >&2; exit 2 ;;
esac
[[ $seconds =~ ^[0-9]+$ && $seconds -gt 0 ]] || { echo "fuzz.sh: SECONDS must be a positive integer, not '$seconds'" >&2; exit 2; }
command -v clang++-14 >/dev/null || { echo "fuzz.sh: clang++-14 missing: install the Debian packages clang-14 libclang-rt-14-dev (bash tools/setup.sh)" >&2; exit 1; }

build=$root/build/fuzz
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DEXC_FUZZ=ON -DEXC_BUILD_PLANT=OFF -DEXC_VM_TESTS=OFF -DEXC_WERROR=ON >"$build.configure.log" 2>&1 \
  || { cat "$build.configure.log"; exit 1; }
cmake --build "$build" -j2 --target "fuzz_$target"

seeds=$root/tests/fuzz/$corpus_name
work=$build/corpus_$target            # grows with what libFuzzer finds; seeds stay as they are
artifacts=$build/artifacts_$target/
mkdir -p "$work" "$artifacts"
rm -f "$artifacts"/crash-* "$artifacts"/leak-* "$artifacts"/timeout-* "$artifacts"/oom-*
log=$build/fuzz_$target.log
echo "fuzz.sh: running fuzz_$target for ${seconds} s (log: $log)"
set +e
(cd "$build" && "$build/bin/fuzz_$target" "$work" "$seeds" -dict="$dict" -max_total_time="$seconds" \
  -max_len=8192 -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$artifacts" -print_final_stats=1 "$@") >"$log" 2>&1
rc=$?
set -e
grep -E "^stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)" "$log" || tail -20 "$log"
echo "fuzz.sh: corpus $(ls "$work" | wc -l) inputs in $work"
found=0
for f in "$artifacts"/crash-* "$artifacts"/leak-* "$artifacts"/timeout-* "$artifacts"/oom-*; do
  [[ -e $f ]] || continue
  found=1
  cp "$f" "$seeds/$(basename "$f")"
  echo "fuzz.sh: FOUND $(basename "$f"), kept as a regression input in tests/fuzz/$corpus_name/"
done
if ((found)); then
  grep -E -A12 "ERROR|invariant broken|runtime error" "$log" | head -40
  exit 1
fi
if ((rc != 0)); then
  echo "fuzz.sh: fuzzer exited $rc without an artifact"; tail -30 "$log"; exit 1
fi
echo "fuzz.sh: nothing found in ${seconds} s"
