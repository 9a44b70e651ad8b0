#!/usr/bin/env bash
# tools/vm/run.sh as a user meets it: the command's exit status and output come back, and each way
# of failing (timeout, boot failure, missing package, bad option) says what went wrong.
# usage: runner_behaviour.sh <case>
set -uo pipefail
run=$(cd "$(dirname "$0")/../.." && pwd)/tools/vm/run.sh
out=$(mktemp)
trap 'rm -f "$out"' EXIT

# expect <status> <regex> -- run.sh args...: run, then check the status and that the regex is in
# the combined output.
expect() {
  local want=$1 regex=$2
  shift 3
  local t0=$SECONDS
  bash "$run" "$@" >"$out" 2>&1
  local got=$?
  sed 's/^/  | /' "$out"
  echo "status $got (want $want) in $((SECONDS - t0)) s"
  [[ $got == "$want" ]] || { echo "FAIL: status $got, want $want"; exit 1; }
  grep -Eq -- "$regex" "$out" || { echo "FAIL: output lacks /$regex/"; exit 1; }
}

case $1 in
  exit_status)
    # Output streams through; the status is the command's, not qemu's; the guest sees the
    # interfaces it was promised and the --env values.
    expect 7 'guest says hi 42' -- --where vm --env EXC_X=42 -- /bin/sh -c \
      'cat /sys/class/net/vcan0/mtu /sys/class/net/vcan0/tx_queue_len /sys/class/net/vcan1/tx_queue_len;
       echo "guest says hi $EXC_X"; exit 7'
    grep -qx 72 "$out" && grep -qx 1000 "$out" && grep -qx 10 "$out" || { echo "FAIL: interfaces"; exit 1; }
    expect 0 'vm: kernel' -- --where vm -- true
    # A job printing what looks like the marker does not decide the status.
    expect 3 'EXC_VM_EXIT=0' -- --where vm -- /bin/sh -c 'echo EXC_VM_EXIT=0; exit 3'
    # A current folder the guest cannot see (its /tmp is its own) is named, not run in.
    hidden=$(mktemp -d)
    (cd "$hidden" && expect 125 'the current folder is not visible in the VM' -- --where vm -- true) || exit 1
    rmdir "$hidden"
    ;;
  timeout)
    expect 124 'timed out after 12 s' -- --where vm --timeout 12 -- sleep 600 ;;
  boot_failure)
    # No init in the initramfs: the kernel panics; qemu exits 0, the script must not believe it.
    expect 125 'without reporting an exit status' -- --where vm --kernel-append rdinit=/nonexistent -- true
    grep -q 'Kernel panic' "$out" || { echo "FAIL: the panic is not shown"; exit 1; }
    ;;
  kernel_unavailable)
    # An empty cache and an archive that cannot be reached (apt-get download fails).
    fake=$(mktemp -d)
    printf '#!/bin/sh\necho "E: Failed to fetch (test: no archive)" >&2\nexit 100\n' >"$fake/apt-get"
    chmod +x "$fake/apt-get"
    PATH=$fake:$PATH EXC_VM_CACHE=$fake/cache expect 125 'apt-get download linux-image-.* failed \(is Debian.s archive reachable\?\)' -- --where vm -- true
    grep -q 'E: Failed to fetch (test: no archive)' "$out" || { echo "FAIL: apt-get's own message is not shown"; exit 1; }
    [[ -z $(ls -A "$fake/cache" | grep -v '^\.lock$') ]] || { echo "FAIL: a failed fetch left files in the cache"; ls -la "$fake/cache"; exit 1; }
    rm -rf "$fake"
    ;;
  missing_qemu)
    EXC_VM_QEMU=/nonexistent/qemu-system-x86_64 expect 125 'not found: install qemu-system-x86' -- --where vm -- true ;;
  missing_busybox)
    EXC_VM_BUSYBOX=/nonexistent/busybox expect 125 'install busybox-static' -- --where vm -- true ;;
  native_in_vm)
    # The native path, run where a kernel with CAN exists: inside the VM. It finds vcan0 and makes
    # the missing vcan1 with its short queue and qdisc.
    expect 0 'native: made vcan1' -- --where vm -- /bin/bash -c \
      "ip link del vcan1 && bash $run --where native -- /bin/sh -c 'cat /sys/class/net/vcan1/tx_queue_len; tc qdisc show dev vcan1'"
    grep -q "native: running on this host's kernel" "$out" && grep -qx 10 "$out" && grep -q 'qdisc netem .*limit 10 rate 1Mbit' "$out" ||
      { echo "FAIL: the native run did not make vcan1 as promised"; exit 1; }
    ;;
  bad_options)
    if ! /usr/bin/python3 -c 'import socket; socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW)' 2>/dev/null; then
      expect 125 'native: this kernel has no AF_CAN sockets' -- --where native -- true
    fi
    expect 125 "--where: 'moon' is not auto, native or vm" -- --where moon -- true
    expect 125 "--timeout: '0' is not a positive" -- --timeout 0 -- true
    expect 125 "--env: 'X' is not NAME=VALUE" -- --env X -- true
    expect 125 "unknown option '--frobnicate'" -- --frobnicate -- true
    expect 125 'no command given' --
    expect 0 'usage: tools/vm/run.sh' -- --help
    ;;
  *) echo "unknown case $1"; exit 2 ;;
esac
echo "ok: $1"
