#!/usr/bin/env bash
# systemd-analyze verify on the unit as installed. systemd 252's verify takes --root=DIR and then
# resolves the unit, its ExecStart/ExecStartPre binaries and the targets it names inside DIR; so
# DIR is the staged install plus what a Debian root has besides the package: the host's
# .target/.slice units (else "Unit sysinit.target not found") and /sbin/ip (the bring-up).
# verify exits 0 on unknown or misplaced directives (it only warns), so any output fails too.
# Then two broken units show that the check fails: a missing binary and a misspelt directive.
source "$(dirname "$0")/common.sh"
root=$tmp/root
stage "$root"
mkdir -p "$root/usr/lib/systemd/system" "$root/sbin"
cp -a /usr/lib/systemd/system/*.target /usr/lib/systemd/system/*.slice "$root/usr/lib/systemd/system/"
cp /usr/bin/ip "$root/sbin/ip"
unit=$root/lib/systemd/system/excavator-controller.service

verify() {  # prints systemd-analyze's output; status 0 only when it passed and said nothing
  local out rc=0
  out=$(systemd-analyze verify --man=no --root="$root" excavator-controller.service 2>&1) || rc=$?
  printf '%s\n' "$out"
  [[ $rc -eq 0 && -z $out ]]
}

verify || fail "the installed unit does not verify"
echo "ok installed unit verifies (exit 0, no warnings)"

cp "$unit" "$tmp/unit.good"
mv "$root/usr/bin/excavator_controller" "$tmp/"
if verify; then fail "verify passed without /usr/bin/excavator_controller"; fi
echo "ok broken: missing ExecStart binary is caught"
mv "$tmp/excavator_controller" "$root/usr/bin/"

sed 's/^LimitMEMLOCK=/LimitMEMLOK=/' "$tmp/unit.good" >"$unit"
if verify; then fail "verify passed a misspelt directive"; fi
echo "ok broken: misspelt directive (LimitMEMLOK=) is caught"

cp "$tmp/unit.good" "$unit"
verify || fail "restored unit does not verify"
echo "PASS"
