#!/usr/bin/env bash
# Checks that the committed registration fixtures are what the committed NumPy reference
# writes (so the golden tests compare against that script and nothing else): the same
# structure, names and integers, and numbers equal to 1e-9 (relative to their size, at
# least 1). Exact equality would fail on another CPU, whose BLAS rounds differently.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
python=${1:-"$root/.venv/bin/python"}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$python" "$root/python/reference/tps_reference.py" fixtures "$tmp" >/dev/null
for f in tps_fit.json tps_rpm.json; do
    if ! "$python" - "$tmp/$f" "$root/registration/tests/fixtures/$f" <<'PY'
import json, sys

def same(a, b, path):
    if isinstance(a, float) or isinstance(b, float):
        ok = isinstance(a, (int, float)) and isinstance(b, (int, float)) and abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))
    elif isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys():
        return all(same(a[k], b[k], f"{path}.{k}") for k in a)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return all(same(x, y, f"{path}[{i}]") for i, (x, y) in enumerate(zip(a, b)))
    else:
        ok = a == b
    if not ok:
        print(f"  at {path or 'the top'}: {str(a)[:60]} written, {str(b)[:60]} committed", file=sys.stderr)
    return ok

with open(sys.argv[1]) as written, open(sys.argv[2]) as committed:
    sys.exit(0 if same(json.load(written), json.load(committed), "") else 1)
PY
    then
        echo "fixture $f differs from what python/reference/tps_reference.py writes" >&2
        exit 1
    fi
done
echo "reference fixtures: up to date"
