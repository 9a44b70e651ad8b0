#!/usr/bin/env bash
# Record + play on the userspace UDP bus, real processes: udp_bus_hub, canrecord on it (candump -L
# and pcap), canplay of generated logs onto it, one after the other:
#   1. 600 periods as fast as possible (--ignore-timestamps --gap-ms 0.2): the recording holds the
#      same frames in the same order (candiff), nothing lost;
#   2. 300 periods at the log's speed: the recording spans the log's 0.3 s (not less, not much more);
#   3. 200 periods at --speed 4, --loop 2: twice the frames, in a quarter of the time each;
#   4. --map (two interfaces in the log, one mapped), --ids, error frames and a bad line skipped
#      (--skip-bad-lines): only the selected frames arrive, the skips are counted by reason;
#   5. without --skip-bad-lines the bad line stops canplay, file:line named, exit 2.
# The pcap holds the same frames (tshark, when installed).
# usage: record_play_udp.sh <bin dir> <hub port>
set -uo pipefail
bin=$1 port=$2
bus=udp:127.0.0.1:$port
out=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  rm -rf "$out"
}
trap cleanup EXIT
fail=0
die() { echo "FAIL: $*"; exit 1; }
expect() {  # expect FILE REGEX...: every regex has a line in FILE
  local f=$1
  shift
  for re in "$@"; do grep -Eq -- "$re" "$f" || { echo "FAIL: no line matching '$re' in $f:"; cat "$f"; fail=1; }; done
}
wait_for() {  # wait_for FILE REGEX SECONDS
  for _ in $(seq $((${3} * 100))); do grep -Eq -- "$2" "$1" 2>/dev/null && return 0; sleep 0.01; done
  return 1
}

"$bin/udp_bus_hub" --listen "127.0.0.1:$port" --stats >"$out/hub.out" 2>&1 &
pids+=($!)
wait_for "$out/hub.out" listening 5 || die "the hub did not start: $(cat "$out/hub.out")"
"$bin/canrecord" --bus "$bus" -o "$out/rec.log" --pcap "$out/rec.pcap" 2>"$out/rec.err" &
rec=$!
pids+=($rec)
wait_for "$out/rec.err" "^canrecord: recording $bus" 5 || die "canrecord did not start: $(cat "$out/rec.err")"

# 1. As fast as the bus takes them.
"$bin/canlog_gen" --cycles 600 -o "$out/p1.log" || die "canlog_gen"
n1=$(wc -l <"$out/p1.log")
"$bin/canplay" -I "$out/p1.log" --bus "$bus" --ignore-timestamps --gap-ms 0.2 2>"$out/play1.err"
rc=$?
cat "$out/play1.err"
[[ $rc == 0 ]] || { echo "FAIL: canplay 1 exited $rc"; fail=1; }
expect "$out/play1.err" "^canplay: sent $n1 frames .*refused \(tx overrun\) 0, send errors 0$"

# 2. At the log's own speed: 300 periods, 0.299 s from the first frame to the last.
"$bin/canlog_gen" --cycles 300 -o "$out/p2.log" || die "canlog_gen"
n2=$(wc -l <"$out/p2.log")
"$bin/canplay" -I "$out/p2.log" --bus "$bus" 2>"$out/play2.err" || { echo "FAIL: canplay 2"; fail=1; }
cat "$out/play2.err"
expect "$out/play2.err" "^canplay: sent $n2 frames "

# 3. Four times as fast, twice.
"$bin/canlog_gen" --cycles 200 -o "$out/p3.log" || die "canlog_gen"
n3=$(($(wc -l <"$out/p3.log") * 2))
"$bin/canplay" -I "$out/p3.log" --bus "$bus" --speed 4 --loop 2 2>"$out/play3.err" || { echo "FAIL: canplay 3"; fail=1; }
cat "$out/play3.err"
expect "$out/play3.err" "^canplay: sent $n3 frames .*\(2 loops of "

# 4. Two interfaces, vcan0 mapped to the bus; only SYNC and VALVE_CMD; error frames; one bad line.
"$bin/canlog_gen" --cycles 200 --error-frames 50 --interface vcan0 -o "$out/v0.log" || die "canlog_gen"
"$bin/canlog_gen" --cycles 200 --interface vcan1 --start 1700000000.0005 -o "$out/v1.log" || die "canlog_gen"
sort -s -k1,1 "$out/v0.log" "$out/v1.log" | sed '500a (1700000000.250000) vcan0 080#XYZ' >"$out/p4.log"
bad_line=501
sed -n "${bad_line}p" "$out/p4.log" | grep -q XYZ || die "the bad line is not at line $bad_line"
n4=400  # SYNC and VALVE_CMD of vcan0's 200 periods
unmapped=$(wc -l <"$out/v1.log")
"$bin/canplay" -I "$out/p4.log" --map "vcan0=$bus" --ids 0x080,0x201 --skip-bad-lines --ignore-timestamps --gap-ms 0.1 \
  2>"$out/play4.err" || { echo "FAIL: canplay 4"; fail=1; }
cat "$out/play4.err"
expect "$out/play4.err" "^canplay: sent $n4 frames " \
  "^canplay: skipped: $unmapped of unmapped interfaces, $((1402 - n4)) not in --ids, 4 error frames, 1 bad lines" \
  "^canplay:   interface vcan1 not mapped: $unmapped frames$"

sleep 0.5  # the last datagrams through the hub
kill -INT "$rec"
wait "$rec"
rc=$?
cat "$out/rec.err"
[[ $rc == 0 ]] || { echo "FAIL: canrecord exited $rc"; fail=1; }
total=$((n1 + n2 + n3 + n4))
expect "$out/rec.err" "^canrecord: $total frames in .* \($total data, 0 error frames\); $total lines to .*; $total packets to " \
  "^canrecord: lost before they were read \(port rx drops\) 0, malformed 0; refused by the writer: candump 0, pcap 0$"

# Split the recording by what each play sent, and compare.
tail -n +1 "$out/rec.log" | head -n "$n1" >"$out/r1.log"
tail -n +$((n1 + 1)) "$out/rec.log" | head -n "$n2" >"$out/r2.log"
tail -n +$((n1 + n2 + 1)) "$out/rec.log" | head -n "$n3" >"$out/r3.log"
tail -n +$((n1 + n2 + n3 + 1)) "$out/rec.log" >"$out/r4.log"
"$bin/candiff" "$out/p1.log" "$out/r1.log" >"$out/d1" 2>&1 || { echo "FAIL: recording 1 differs from the played log"; fail=1; }
echo "1. played vs recorded: $(cat "$out/d1")"
"$bin/candiff" "$out/p2.log" "$out/r2.log" >"$out/d2" 2>&1 || { echo "FAIL: recording 2 differs"; cat "$out/d2"; fail=1; }
"$bin/candiff" "$out/p3.log" <(head -n $((n3 / 2)) "$out/r3.log") >"$out/d3" 2>&1 || { echo "FAIL: recording 3 (loop 1) differs"; cat "$out/d3"; fail=1; }
"$bin/candiff" "$out/p3.log" <(tail -n $((n3 / 2)) "$out/r3.log") >>"$out/d3" 2>&1 || { echo "FAIL: recording 3 (loop 2) differs"; cat "$out/d3"; fail=1; }
"$bin/candiff" --ids 0x080,0x201 "$out/v0.log" "$out/r4.log" >"$out/d4" 2>&1 || { echo "FAIL: recording 4 differs"; cat "$out/d4"; fail=1; }
echo "4. vcan0's SYNC and VALVE_CMD vs recorded: $(cat "$out/d4")"
[[ $(wc -l <"$out/r4.log") == "$n4" ]] || { echo "FAIL: recording 4 has $(wc -l <"$out/r4.log") frames, not $n4"; fail=1; }

# Timing: canplay's own time (absolute deadlines: never sooner than the log says, the 1 ms start
# included) and the span of the recording (receive times: not shorter than the log's either, less
# the first frame's transit).
/usr/bin/python3 - "$out/r2.log" "$out/r3.log" "$out/play2.err" "$out/play3.err" <<'PY' || fail=1
import re, sys
def span(path):
    t = [float(l.split(")")[0][1:]) for l in open(path)]
    return t[-1] - t[0]
def took(path):
    return float(re.search(r"frames in ([0-9.]+) s", open(path).read()).group(1))
s2, s3, p2, p3 = span(sys.argv[1]), span(sys.argv[2]), took(sys.argv[3]), took(sys.argv[4])
print("2. speed 1: canplay took %.3f s, the recording spans %.4f s (log 0.2992 s)" % (p2, s2))
print("3. speed 4, 2 loops: canplay took %.3f s, the recording spans %.4f s (2 x 0.1992 / 4 = 0.0996 s)" % (p3, s3))
ok = 0.299 <= p2 <= 0.6 and 0.0996 <= p3 <= 0.3 and s2 >= 0.29 and s3 >= 0.09
if not ok:
    print("FAIL: canplay's time outside [0.299, 0.6] s / [0.0996, 0.3] s, or a recording shorter than the log")
sys.exit(0 if ok else 1)
PY

# 5. A bad line stops the player, named.
"$bin/canplay" -I "$out/p4.log" --bus "$bus" --ignore-timestamps --gap-ms 0 2>"$out/play5.err"
rc=$?
[[ $rc == 2 ]] || { echo "FAIL: canplay over a bad line exited $rc, not 2"; fail=1; }
expect "$out/play5.err" "^canplay: error: .*p4\.log:$bad_line: bad data" "^canplay: sent $((bad_line - 1)) frames "
grep error "$out/play5.err"

# 6. canplay --loop 0 until SIGINT; meanwhile canrecord stops by itself after --count and --duration.
"$bin/canplay" -I "$out/p3.log" --bus "$bus" --loop 0 --ignore-timestamps --gap-ms 0.2 2>"$out/play6.err" &
play=$!
pids+=($play)
"$bin/canrecord" --bus "$bus" -o "$out/count.log" --count 1000 2>"$out/count.err"
rc=$?
[[ $rc == 0 && $(wc -l <"$out/count.log") == 1000 ]] || { echo "FAIL: canrecord --count 1000: exit $rc, $(wc -l <"$out/count.log") lines"; cat "$out/count.err"; fail=1; }
expect "$out/count.err" "^canrecord: 1000 frames in "
t0=$(date +%s.%N)
"$bin/canrecord" --bus "$bus" -o "$out/duration.log" --duration 0.5 2>"$out/duration.err"
rc=$?
took=$(echo "$(date +%s.%N) - $t0" | bc)
n=$(wc -l <"$out/duration.log")
echo "6. canrecord --count 1000: $(wc -l <"$out/count.log") lines; --duration 0.5: exit $rc after $took s, $n frames"
[[ $rc == 0 ]] && (($(echo "$took >= 0.5 && $took < 2" | bc) && n > 1000)) || { echo "FAIL: canrecord --duration 0.5"; cat "$out/duration.err"; fail=1; }
kill -INT "$play"
wait "$play"
rc=$?
cat "$out/play6.err"
[[ $rc == 0 ]] || { echo "FAIL: canplay --loop 0 exited $rc after SIGINT"; fail=1; }
expect "$out/play6.err" "^canplay: sent [0-9]+ frames in .* loops of .*, stopped by a signal\); refused \(tx overrun\) 0"

# The pcap: the same frames, as Wireshark's dissector reads them.
if command -v tshark >/dev/null; then
  tshark -r "$out/rec.pcap" -T fields -e can.id -e can.len >"$out/pcap.txt" 2>/dev/null
  /usr/bin/python3 - "$out/pcap.txt" "$out/rec.log" <<'PY' || fail=1
import collections, sys
pcap = collections.Counter(tuple(int(x) for x in l.split()) for l in open(sys.argv[1]) if l.strip())
log = collections.Counter()
for l in open(sys.argv[2]):
    tok = l.split()[2]
    ident, data = tok.split("#", 1)
    if data.startswith("#"):
        data = data[2:]  # FD: the flags digit
    log[(int(ident, 16), len(data) // 2)] += 1
if pcap == log:
    print("pcap: %d packets, per id and length as in the log (tshark)" % sum(pcap.values()))
else:
    print("FAIL: the pcap's frames differ from the log's (id, length): pcap %s, log %s" % (sorted(pcap.items()), sorted(log.items())))
    sys.exit(1)
PY
else
  echo "pcap: tshark not installed, not checked"
fi
kill -TERM "${pids[0]}"
wait "${pids[0]}"
grep "^total" "$out/hub.out"
exit "$fail"
