#!/usr/bin/env bash
# docs/bus.md quotes busload's verdict lines: they are what busload prints for the DBC now.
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
