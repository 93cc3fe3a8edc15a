#!/usr/bin/env bash
# Checks that the committed registration fixtures are exactly what the committed NumPy
# reference writes (so the golden tests compare against that script and nothing else).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
python=${1:-"$root/.venv/bin/python"}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$python" "$root/python/reference/tps_reference.py" fixtures "$tmp" >/dev/null
for f in tps_fit.json tps_rpm.json; do
    if ! cmp -s "$tmp/$f" "$root/registration/tests/fixtures/$f"; then
        echo "fixture $f differs from what python/reference/tps_reference.py writes" >&2
        exit 1
    fi
done
echo "reference fixtures: up to date"
