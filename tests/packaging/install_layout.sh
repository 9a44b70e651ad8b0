#!/usr/bin/env bash
# cmake --install into a staging root: every file the unit and the package need is there, the
# programs run, and an install that would write outside the staging root is refused.
source "$(dirname "$0")/common.sh"
root=$tmp/root
stage "$root"
for f in "${expected_files[@]}"; do
  [[ -f $root/$f ]] || fail "missing /$f"
  echo "ok /$f"
done
[[ -x $root/usr/bin/excavator_controller ]] || fail "excavator_controller not executable"
# Nothing of the bench: an ECU build has no plant (and no canplay: it sends frames).
for f in excavator_plant excavator_bench excavator_sim canplay; do
  [[ ! -e $root/usr/bin/$f ]] || fail "/usr/bin/$f installed; it is not an ECU program"
done
# shellcheck disable=SC2086 # the emulator is a command and its options (empty natively)
# (captured first: grep -q stops reading at the match, and with pipefail the writer's SIGPIPE would
# fail the pipeline)
help=$(${EXC_PKG_EMULATOR:-} "$root/usr/bin/excavator_controller" --help) || fail "installed controller --help exited $?"
grep -q -- "--rt-priority" <<<"$help" || fail "installed controller --help: no --rt-priority in it"
# The installed paths the unit passes are accepted by the installed controller (it refuses
# them, e.g. a missing --tuning file, before opening the bus).
out=$(${EXC_PKG_EMULATOR:-} "$root/usr/bin/excavator_controller" --machine "$root/etc/excavator/machine.toml" \
      --dbc "$root/usr/share/excavator/excavator.dbc" \
      --tuning "$root/etc/excavator/tuning.toml" --bus socketcan:nosuch0 2>&1) && fail "opened nosuch0?"
grep -q "nosuch0" <<<"$out" || fail "controller did not get as far as the bus: $out"
echo "ok installed controller loads the installed machine file, DBC and tuning (stops at the bus: $out)"
# The shipped configuration is a machine's: a crossed barrier faults (record is a bench setting).
cfg=$(${EXC_PKG_EMULATOR:-} "$root/usr/bin/excavator_controller" --machine "$root/etc/excavator/machine.toml" \
      --dbc "$root/usr/share/excavator/excavator.dbc" --tuning "$root/etc/excavator/tuning.toml" --check-config 2>&1) ||
  fail "installed controller --check-config on the installed files exited $?: $cfg"
grep -q "barrier crossing: fault" <<<"$cfg" || fail "the installed tuning does not fault on a crossed barrier: $cfg"
grep -q "contour: none until a job" <<<"$cfg" || fail "the installed configuration holds a contour: $cfg"
echo "ok installed configuration: $(grep 'barrier crossing' <<<"$cfg" | sed 's/^ *//')"
# The ECU starts without a scenario: neither the unit nor its settings name one.
for f in lib/systemd/system/excavator-controller.service etc/default/excavator-controller; do
  if grep -v '^#' "$root/$f" | grep -qi 'scenario'; then fail "/$f names a scenario"; fi
done
echo "ok the unit and /etc/default/excavator-controller name no scenario"
# --prefix elsewhere without a matching layout would write /etc and /lib of this machine: refused.
if cmake --install "$build" --prefix "$tmp/elsewhere" >"$tmp/refused.log" 2>&1; then fail "--prefix $tmp/elsewhere accepted"; fi
grep -q "DESTDIR=<root>" "$tmp/refused.log" || { cat "$tmp/refused.log"; fail "refusal message"; }
echo "ok --prefix other than /usr refused"
echo "PASS"
