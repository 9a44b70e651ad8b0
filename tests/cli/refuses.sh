#!/usr/bin/env bash
# A program given bad input refuses it before anything moves:
#   refuses.sh [options] RC REGEX -- PROGRAM ARGS...
# runs PROGRAM ARGS and asserts that its exit status is RC, that its output (stdout and stderr)
# matches the extended regular expression REGEX, and that it printed no ": ready on" line (the
# controller and the plant print one just before their loop; the bench echoes its children's).
# Options:
#   --not REGEX          the output must not match REGEX either (repeatable)
#   --edit SRC SED_EXPR  write SRC through `sed -e SED_EXPR` to a temporary file that the word
#                        @EDITED@ in ARGS stands for (the edit must change the text: a bad input
#                        made from the repository's live files, not a stale copy)
#   --hub HUB_BIN PORT   a udp_bus_hub listens on 127.0.0.1:PORT while PROGRAM runs (give PROGRAM
#                        --bus udp:127.0.0.1:PORT); afterwards its counters must show that no node
#                        joined and no datagram arrived: PROGRAM never opened the bus (a port
#                        announces itself to the hub when it opens), let alone sent a frame
#   --expect-join        with --hub, the opposite: the hub must have seen a node (the check of
#                        the check: a program that opens the bus before it fails is caught)
set -u
nots=() edit_src="" edit_expr="" hub_bin="" port="" expect_join=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --not) nots+=("$2"); shift 2 ;;
    --edit) edit_src=$2 edit_expr=$3; shift 3 ;;
    --hub) hub_bin=$2 port=$3; shift 3 ;;
    --expect-join) expect_join=1; shift ;;
    *) break ;;
  esac
done
if [[ $# -lt 4 || $3 != "--" ]]; then
  echo "usage: refuses.sh [--not REGEX] [--edit SRC SED_EXPR] [--hub HUB_BIN PORT [--expect-join]] RC REGEX -- PROGRAM ARGS..." >&2
  exit 2
fi
want_rc=$1 regex=$2
shift 3

tmp=$(mktemp -d)
hub_pid=""
cleanup() {
  [[ -n $hub_pid ]] && kill "$hub_pid" 2>/dev/null && wait "$hub_pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT

args=("$@")
if [[ -n $edit_src ]]; then
  sed -e "$edit_expr" "$edit_src" >"$tmp/edited.toml" || { echo "FAIL: sed -e '$edit_expr' $edit_src"; exit 1; }
  if cmp -s "$edit_src" "$tmp/edited.toml"; then
    echo "FAIL: the edit '$edit_expr' did not change $edit_src (the file changed? update the test)"
    exit 1
  fi
  for i in "${!args[@]}"; do [[ ${args[$i]} == @EDITED@ ]] && args[$i]=$tmp/edited.toml; done
fi

if [[ -n $hub_bin ]]; then
  "$hub_bin" --listen "127.0.0.1:$port" --stats >"$tmp/hub.out" 2>&1 &
  hub_pid=$!
  for _ in $(seq 50); do
    grep -q "listening" "$tmp/hub.out" && break
    sleep 0.1
  done
  grep -q "listening" "$tmp/hub.out" || { echo "FAIL: the hub did not start on 127.0.0.1:$port"; cat "$tmp/hub.out"; exit 1; }
fi

timeout 60 "${args[@]}" >"$tmp/out" 2>&1
rc=$?
echo "--- ${args[*]} (exit status $rc):"
cat "$tmp/out"
echo "---"
fail=0
if [[ $rc -ne $want_rc ]]; then echo "FAIL: exit status $rc, expected $want_rc"; fail=1; fi
if ! grep -Eq -e "$regex" "$tmp/out"; then echo "FAIL: the output does not match: $regex"; fail=1; fi
if grep -Eq -e ": ready on" "$tmp/out"; then echo "FAIL: the program got as far as its ready line"; fail=1; fi
for n in "${nots[@]+"${nots[@]}"}"; do
  if grep -Eq -e "$n" "$tmp/out"; then echo "FAIL: the output matches: $n"; fail=1; fi
done

if [[ -n $hub_bin ]]; then
  kill -TERM "$hub_pid"
  wait "$hub_pid"
  hub_pid=""
  total=$(grep "^total:" "$tmp/hub.out")
  echo "hub: $total"
  if [[ -z $total ]]; then
    echo "FAIL: the hub printed no counters"; cat "$tmp/hub.out"; fail=1
  elif [[ $expect_join -eq 1 ]]; then
    [[ $total =~ "total: peers 0 " ]] && { echo "FAIL: no node joined the hub (expected one)"; fail=1; }
  else
    [[ $total =~ "total: peers 0 rx_datagrams 0 " ]] || { echo "FAIL: something opened the bus or sent on it"; fail=1; }
  fi
fi
[[ $fail -eq 0 ]] && echo "PASS"
exit "$fail"
