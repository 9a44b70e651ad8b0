#!/usr/bin/env bash
# A paper case with CiA 406 encoders on every joint (the canopen_cia406 profile, docs/devices.md),
# from a machine file whose [devices] says so: the two-process lockstep run on the UDP bus
# (excavator_bench) gives the in-process run's bits (excavator_sim), every bound kept, and its
# first armed sample is at 72 ms, after the encoders' bring-up (a machine file the programs
# ignored would arm at 0). The bench's CSV starts at the first armed period, the in-process one
# has every period: the rows before the arm are left out of the comparison.
# With the profile canopen_cia406_srdo the encoders also send their SRDOs, which the controller
# checks: a missing or failing SRDO would keep it from arming, or make it safe.
# usage: cia406_bus_equals_inprocess.sh <source dir> <bin dir> <case 1|2> <hub port> [profile]
set -euo pipefail
src=$1 bin=$2 case=$3 port=$4 profile=${5:-canopen_cia406}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
sed "s/^\(boom\|arm\|bucket\)_encoder = \"native\"/\1_encoder = \"$profile\"/" "$src/config/machine.toml" >"$dir/machine.toml"
[[ $(grep -c "_encoder = \"$profile\"" "$dir/machine.toml") == 3 ]] || { echo "FAIL: the machine file's [devices] did not change"; exit 1; }
run=(--case "$case" --controller proposed --machine "$dir/machine.toml")
"$bin/excavator_sim" "${run[@]}" -o "$dir/inprocess" --quiet >/dev/null
"$bin/excavator_bench" "${run[@]}" --mode lockstep --bus "udp:127.0.0.1:$port" -o "$dir/bus" --quiet
/usr/bin/python3 - "$dir"/inprocess/*.csv "$dir"/bus/*.csv "$dir"/bus/*.json <<'PY'
import json, sys
inproc, bus = (open(p).read().splitlines() for p in sys.argv[1:3])
t0 = float(bus[1].split(",")[0])
print("the bus run's first armed sample at %.3f s" % t0)
armed = [bus[0]] + [r for r in inproc[1:] if float(r.split(",")[0]) >= t0 - 1e-9]
ok = abs(t0 - 0.072) < 1e-9
if armed != bus:
    k = next((i for i, (a, b) in enumerate(zip(armed, bus)) if a != b), min(len(armed), len(bus)))
    print(f"FAIL: row {k} differs ({len(armed)} in-process rows from {t0} s, {len(bus)} bus rows)")
    ok = False
else:
    print(f"identical from the arm: {len(bus) - 1} samples")
s = json.load(open(sys.argv[3]))
v = [s["bound_violations_n"], s["bound_violations_t"], s["bound_violations_phi"]]
print("bound violations n, t, phi:", v, " max |eps_n| %.3f mm" % (s["max_abs_eps_n"] * 1e3))
sys.exit(0 if ok and v == [0, 0, 0] and s["cycles"] > 0 else 1)
PY
