#!/usr/bin/env bash
# The live view in a real browser (Debian's headless Chromium, driven by view_page.mjs), judged
# against the bus by view_check.py (canmatrix's decode of the controller's black box).
#   live   a lockstep bench with --view: the page loads while it runs, its charts receive data
#          that equal the bus frames, the screenshot's charts are not blank; when the run ends,
#          the page says so and logs no error (the stream ends cleanly, and is not retried)
#   fault  a lockstep bench with --view, and bad-CRC copies of the arm encoder's frames flooding
#          the bus from 20 s: the controller's E2E error window trips (e2e_errors), and the
#          status panel names the fault within 200 ms of the controller sending it (lockstep:
#          a real-time run would share the two cores with Chromium's start-up)
#   log    excavator_view --log on a recorded black box: scrubbing shows the log's samples; then
#          a golden log opened on the page (uploaded) takes its place
#   vendor excavator_view --log with a vendor's DBC (tests/view/vendor_devices.dbc: Motorola,
#          multiplexed, float, extended id, value labels) on a log of random frames: no charts,
#          the signals table equals canmatrix's decode of each message's last frame
# usage: view_browser.sh <bin dir> <udp port> <http port> live|fault|log|vendor
set -uo pipefail
bin=$(cd "$1" && pwd) port=$2 http=$3 what=$4
here=$(cd "$(dirname "$0")" && pwd) src=$(cd "$here/../.." && pwd)
out=$(mktemp -d)
keep=${EXC_TEST_OUTPUT:-}
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null; done
  wait 2>/dev/null
  if [[ -n $keep ]]; then mkdir -p "$keep" && cp -r "$out"/. "$keep"/; fi
  rm -rf "$out"
}
trap cleanup EXIT
die() { echo "FAIL: $*"; exit 1; }
[[ -d $here/node_modules/puppeteer-core ]] || die "puppeteer-core is not installed in $here (bash tools/setup.sh runs npm ci there)"
[[ -x /usr/bin/chromium ]] || die "/usr/bin/chromium is missing (bash tools/setup.sh installs Debian's chromium)"
dbc=$src/config/excavator.dbc

# Starts the bench in the background and waits for the view's URL.
bench() {
  "$bin/excavator_bench" --case 1 --controller proposed --bus "udp:127.0.0.1:$port" --view --view-listen "$http" \
    --blackbox "$out/bb.log" --quiet "$@" >"$out/bench.out" 2>"$out/bench.err" &
  pids+=($!)
  for _ in $(seq 300); do grep -q "live view at" "$out/bench.err" && return 0; sleep 0.05; done
  cat "$out/bench.err"
  die "the bench did not print the view's URL"
}
url=http://127.0.0.1:$http/
case $what in
  live)
    # The page keeps the whole run (60 s of controller time): at any moment of the looks the x-y
    # chart holds the contour's motion (0-8 s), however fast the lockstep bench has got.
    bench --mode lockstep --duration 60 --view-history-s 60
    node "$here/view_page.mjs" live "$url" "$out" || { cat "$out/live.json"; die "the browser run failed"; }
    wait "${pids[@]}" || die "the bench failed: $(tail -5 "$out/bench.err")"
    pids=()
    /usr/bin/python3 "$here/view_check.py" live "$out" "$out/bb.log" "$dbc"
    ;;
  fault)
    bench --mode lockstep --duration 40 --inject ENC_ARM:flood,per_ms=2,from_s=20
    node "$here/view_page.mjs" fault "$url" "$out" || { cat "$out/fault.json"; die "the browser run failed"; }
    wait "${pids[@]}"
    pids=()
    /usr/bin/python3 "$here/view_check.py" fault "$out" "$out/bb.log" "$dbc" e2e_errors 200
    ;;
  log)
    "$bin/excavator_sim" --case 1 --controller proposed --duration 3 --blackbox "$out/bb.log" -o "$out" >/dev/null 2>&1 ||
      die "excavator_sim did not record a black box"
    "$bin/excavator_view" --log "$out/bb.log" --listen "$http" >"$out/view.out" 2>&1 &
    pids+=($!)
    for _ in $(seq 100); do grep -q "http://" "$out/view.out" && break; sleep 0.05; done
    upload=$src/tests/golden/case2_proposed.log  # then opened on the page: an upload
    node "$here/view_page.mjs" log "$url" "$out" "$upload" || { cat "$out/log.json"; die "the browser run failed"; }
    /usr/bin/python3 "$here/view_check.py" log "$out" "$out/bb.log" "$dbc" "$upload"
    ;;
  vendor)
    vdbc=$here/vendor_devices.dbc
    /usr/bin/python3 "$here/view_check.py" vendor-log "$vdbc" "$out/vendor.log" || die "no vendor log written"
    "$bin/excavator_view" --dbc "$vdbc" --log "$out/vendor.log" --listen "$http" >"$out/view.out" 2>&1 &
    pids+=($!)
    for _ in $(seq 100); do grep -q "http://" "$out/view.out" && break; sleep 0.05; done
    grep -q "signals only" "$out/view.out" || die "the view did not say it shows the signals only: $(cat "$out/view.out")"
    node "$here/view_page.mjs" signals "$url" "$out" || { cat "$out/signals.json"; die "the browser run failed"; }
    /usr/bin/python3 "$here/view_check.py" vendor "$out" "$out/vendor.log" "$vdbc"
    ;;
  *) die "usage: view_browser.sh <bin dir> <udp port> <http port> live|fault|log|vendor" ;;
esac
