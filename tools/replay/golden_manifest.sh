# Sourced by regolden.sh and add_golden.sh: the one reader of tests/golden/manifest.txt.
# A line is `name | scenario (recording and replay) | recording only`; the third column `@kept`
# marks a log kept as it was recorded (a bench or ECU black box): it is never re-recorded, only
# its controller outputs re-derived from its logged inputs.
# Paths in the manifest are relative to the repository root; tests/golden/ stands for the folder
# the goldens are in (GOLDEN_DIR), so that the scripts' tests can work on a copy.

readonly GOLDEN_KEPT=@kept
readonly GOLDEN_NAME_RE='^[a-z][a-z0-9_]*$'

# golden_lines MANIFEST: prints "name<TAB>scenario<TAB>recording" for each entry, whitespace trimmed.
golden_lines() {
  local name scenario recording
  while IFS='|' read -r name scenario recording; do
    name=${name//[[:space:]]/}
    [[ -z $name || $name == \#* ]] && continue
    read -r scenario <<<"$scenario"
    read -r recording <<<"$recording"
    printf '%s\t%s\t%s\n' "$name" "$scenario" "$recording"
  done <"$1"
}

# golden_paths TEXT: TEXT with tests/golden/ replaced by "$GOLDEN_DIR/".
golden_paths() { printf '%s' "${1//tests\/golden\//$GOLDEN_DIR/}"; }
