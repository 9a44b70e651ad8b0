#!/usr/bin/env bash
# docs/bus.md quotes busload's verdict lines: they are what busload prints for the DBC now; and
# BENCHMARKS.md's bus load row (tools/benchmarks/run.sh) is busload's periodic + events figure.
# usage: docs_bus_load.sh <busload> <repo>
set -euo pipefail
busload=$1 repo=$2
out=$("$busload" --dbc "$repo/config/excavator.dbc")
quoted=$(grep -E '^    (total \(periodic|event messages|verdict:)' "$repo/docs/bus.md" | sed 's/^    //')
printed=$(grep -E '^(total \(periodic|event messages|verdict:)' <<<"$out")
[[ $(wc -l <<<"$quoted") == 3 ]] || { echo "FAIL: docs/bus.md quotes $(wc -l <<<"$quoted") of busload's 3 verdict lines"; exit 1; }
if [[ $quoted != "$printed" ]]; then
  echo "FAIL: docs/bus.md's bus load is not busload's:"
  diff <(echo "$quoted") <(echo "$printed") || true
  exit 1
fi
echo "docs/bus.md quotes busload's verdict as printed:"
echo "$printed"
load=$(sed -nE 's/.*periodic \+ events ([0-9.]+) %.*/\1/p' <<<"$out")
[[ -n $load ]] || { echo "FAIL: busload printed no 'periodic + events' figure"; exit 1; }
row=$(grep -E '^\| Bus load from the DBC' "$repo/BENCHMARKS.md" || true)
if [[ $row != *"| $load % |"* ]]; then
  echo "FAIL: BENCHMARKS.md's bus load row is not busload's $load % (bash tools/benchmarks/run.sh writes it):"
  echo "  ${row:-no row '| Bus load from the DBC'}"
  exit 1
fi
echo "BENCHMARKS.md: $row"
