#!/usr/bin/env bash
# The black box's file I/O happens on its drain thread, never on the controller's loop thread:
# strace follows a lockstep bench run (one trace file per thread, -ff, so no call is split
# between threads; -ttt to order them); in the controller process every write to the black-box
# file's descriptor, from its openat to its close, comes from a thread other than the main
# (loop) thread, and so does the close.
# usage: blackbox_writes_off_the_loop_thread.sh <bin dir> <hub port>
set -euo pipefail
bin=$1 port=$2
command -v strace >/dev/null || { echo "strace not found: install strace (bash tools/setup.sh does)"; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
mkdir "$out/trace"
# Under the ASan preset: LeakSanitizer cannot run under ptrace; leaks are checked by every other test.
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0"
strace -ff -ttt -qq -e trace=openat,write,close,clone,clone3 -o "$out/trace/t" \
  "$bin/excavator_bench" --case 1 --controller proposed --mode lockstep --bus "udp:127.0.0.1:$port" --duration 2 \
  --blackbox "$out/bb.log" -o "$out" --quiet >"$out/bench.txt" 2>&1 || { cat "$out/bench.txt"; exit 1; }
/usr/bin/python3 - "$out/trace" "$out/bb.log" <<'PY'
import glob, os, re, sys
trace_dir, log = sys.argv[1], sys.argv[2]
calls = []  # (time, tid, text)
for path in glob.glob(os.path.join(trace_dir, "t.*")):
    tid = path.rsplit(".", 1)[1]
    for line in open(path):
        m = re.match(r"(\d+\.\d+) (.*)$", line.rstrip("\n"))
        if m:
            calls.append((float(m.group(1)), tid, m.group(2)))
calls.sort()
opener = fd = None
for _, tid, text in calls:
    m = re.match(r'openat\(AT_FDCWD, "%s", .*\) = (\d+)$' % re.escape(log), text)
    if m:
        opener, fd = tid, m.group(1)
if opener is None:
    sys.exit("FAIL: no openat of the black-box file in the trace")
threads = {opener}
for _, tid, text in calls:  # the threads the controller process makes
    m = re.match(r"clone3?\(.*CLONE_THREAD.*\) = (\d+)$", text)
    if m and tid in threads:
        threads.add(m.group(1))
writes, closer, open_now = {}, None, False
for _, tid, text in calls:
    if tid not in threads:
        continue
    if re.match(r'openat\(AT_FDCWD, "%s", ' % re.escape(log), text):
        open_now = True
    elif open_now and re.match(r"close\(%s\)" % fd, text):
        open_now, closer = False, tid
    elif open_now and re.match(r"write\(%s, " % fd, text):
        writes[tid] = writes.get(tid, 0) + 1
print("controller main thread %s opened the black box as fd %s; its threads %s; writes to it by thread %s; "
      "closed by %s" % (opener, fd, sorted(threads), writes, closer))
if not writes:
    sys.exit("FAIL: no write to the black-box file at all")
if opener in writes or closer == opener:
    sys.exit("FAIL: the loop (main) thread wrote to or closed the black-box file")
if closer is None:
    sys.exit("FAIL: the black-box file was never closed")
PY
