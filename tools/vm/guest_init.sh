#!/bin/busybox sh
# /init of the VM's initramfs (busybox sh, PID 1). Loads the CAN, qdisc and 9p modules, mounts
# the host's root read-only over 9p (so the host's own binaries and libraries run unchanged),
# puts the writable shares over it, creates the CAN interfaces, runs the job chrooted into the
# host's root, prints the marker line the host trusts for the exit status, and powers off.
# Files beside it in the initramfs: /modules/*.ko with /modules/order, /job/{run.sh,shares,vcan,nonce}.
/bin/busybox mkdir -p /proc /sys /dev /host /usr/bin /usr/sbin /sbin
/bin/busybox --install -s
export PATH=/bin:/sbin:/usr/bin:/usr/sbin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev 2>/dev/null
t0=$(cut -d' ' -f1 /proc/uptime)

# The exit status: a marker line on the console (a kernel panic also ends qemu with status 0,
# so the host believes only this line), then isa-debug-exit with it, then power off.
finish() {
  echo "EXC_VM_EXIT_$(cat /job/nonce)=$1"
  sync
  printf "\\$(printf %03o "$1")" | dd of=/dev/port bs=1 seek=244 count=1 2>/dev/null
  poweroff -f
}
fail() {
  echo "vm: $*"
  finish 125
}

while read -r m; do
  insmod "/modules/$m.ko" || fail "insmod $m failed"
done </modules/order

mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=512000,cache=loose hostroot /host ||
  fail "cannot mount the host's root over 9p"
mount -t proc proc /host/proc
mount -t sysfs sys /host/sys
mount -t devtmpfs dev /host/dev
mkdir -p /host/dev/pts /host/dev/shm 2>/dev/null
mount -t devpts devpts /host/dev/pts 2>/dev/null
mount -t tmpfs shm /host/dev/shm
mount -t tmpfs tmp /host/tmp
mount -t tmpfs run /host/run
# Writable shares: "<tag> <host path>" per line, mounted over the read-only root at the same path.
while read -r tag path; do
  [ -n "$tag" ] || continue
  mkdir -p "/host$path" 2>/dev/null  # under /tmp (the guest's tmpfs) it does not exist yet
  mount -t 9p -o trans=virtio,version=9p2000.L,msize=512000 "$tag" "/host$path" ||
    fail "cannot mount the writable share $path"
done </job/shares

ip link set lo up
# CAN interfaces, with the host's iproute2 by absolute path (busybox prefers its own applets, and
# its ip has no txqueuelen): "<name> <mtu> <txqueuelen> <qdisc ...>" per line. vcan is a
# no-queue device, so the qdisc is attached explicitly; pfifo_fast's length is txqueuelen, as on a
# real CAN interface.
while read -r name mtu txq qdisc; do
  [ -n "$name" ] || continue
  chroot /host /usr/sbin/ip link add dev "$name" type vcan || fail "ip link add dev $name type vcan failed"
  chroot /host /usr/sbin/ip link set "$name" mtu "$mtu" txqueuelen "$txq" || fail "cannot set mtu $mtu txqueuelen $txq on $name"
  chroot /host /usr/sbin/ip link set "$name" up || fail "cannot bring $name up"
  if [ -n "$qdisc" ]; then
    # shellcheck disable=SC2086 # the qdisc is words
    chroot /host /usr/sbin/tc qdisc replace dev "$name" root $qdisc || fail "tc qdisc replace dev $name root $qdisc failed"
  fi
done </job/vcan

cp /job/run.sh /host/run/exc_vm_job.sh
stty -onlcr 2>/dev/null
t1=$(cut -d' ' -f1 /proc/uptime)
echo "vm: kernel $(uname -r), $(grep -c ^processor /proc/cpuinfo) CPUs; $(cut -d' ' -f1 </job/vcan | tr '\n' ' ')up ${t1} s after boot (init took $(awk "BEGIN{print $t1-$t0}") s)"
chroot /host /bin/bash /run/exc_vm_job.sh </dev/null  # bash: the job is written with printf %q
rc=$?
while read -r tag path; do
  [ -n "$tag" ] && umount "/host$path"
done </job/shares
finish "$rc"
