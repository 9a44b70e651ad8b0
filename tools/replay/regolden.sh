#!/usr/bin/env bash
# Re-records the golden logs of tests/golden/manifest.txt from the simulator (excavator_sim
# --blackbox: the controller's black box of a short closed-loop run, in simulated time), checks
# that each new recording replays equal, and prints what changed against the committed golden
# (candiff, decoded through the DBC), so that a deliberate change of behaviour is one reviewed
# commit: run it, read the differences, commit tests/golden/.
set -euo pipefail
cd "$(dirname "$0")/../.."
usage() {
  cat <<'USAGE'
usage: tools/replay/regolden.sh [--check] [--bin DIR] [NAME...]
  Re-records every golden (or the NAMEs given) into tests/golden/NAME.log and prints what changed.
  --check     record into a temporary folder and only report; exit 1 if any golden would change
  --bin DIR   use the programs in DIR (default: build them, build/default/bin)
USAGE
}
check=0 bin=
names=()
while (($#)); do
  case $1 in
    -h | --help) usage; exit 0 ;;
    --check) check=1 ;;
    --bin) bin=${2:?--bin needs a folder}; shift ;;
    -*) echo "regolden: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    *) names+=("$1") ;;
  esac
  shift
done
if [[ -z $bin ]]; then
  cmake --build --preset default --target excavator_sim excavator_replay candiff >/dev/null
  bin=build/default/bin
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

changed=0 seen=0
while IFS='|' read -r name scenario recording; do
  name=${name//[[:space:]]/}
  [[ -z $name || $name == \#* ]] && continue
  if ((${#names[@]})) && [[ ! " ${names[*]} " == *" $name "* ]]; then continue; fi
  seen=$((seen + 1))
  read -ra scen <<<"$scenario"
  read -ra rec <<<"$recording"
  new=$tmp/$name.log old=tests/golden/$name.log
  "$bin/excavator_sim" "${scen[@]}" "${rec[@]}" --blackbox "$new" --quiet >/dev/null
  "$bin/excavator_replay" "$new" "${scen[@]}" --quiet ||
    { echo "regolden: $name: the new recording does not replay equal (see above)" >&2; exit 1; }
  if [[ ! -f $old ]]; then
    echo "$name: new golden, $(wc -l <"$new") frames"
    changed=1
  elif "$bin/candiff" "$old" "$new" --timestamps --interfaces --all >"$tmp/diff.txt" 2>&1; then
    echo "$name: unchanged ($(wc -l <"$new") frames)"
  else
    echo "$name: CHANGED"
    sed 's/^/  /' "$tmp/diff.txt"
    changed=1
  fi
  ((check)) || cp "$new" "$old"
done <tests/golden/manifest.txt
if ((${#names[@]})) && ((seen != ${#names[@]})); then
  echo "regolden: not every name given is in tests/golden/manifest.txt (${names[*]})" >&2
  exit 2
fi
if ((check)); then
  exit "$changed"
fi
((changed)) && echo "goldens written to tests/golden/: review 'git diff --stat tests/golden' and commit them" || true
