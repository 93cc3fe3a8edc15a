#!/usr/bin/env bash
# Creates the project's Python environment (.venv) from python/requirements.txt.
#
# The environment lives in a cache outside the checkout, keyed by the pinned
# requirements and the interpreter version, so that every clone (and every CI run) on a
# machine shares one 6 GB install; .venv is a link to it. Idempotent: a complete
# environment is reused, an interrupted one (no .complete marker) is rebuilt. A venv
# cannot be moved once made, so it is built in place, under a lock.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
python=${PYTHON:-python3}
cache=${LFD_CACHE:-$HOME/.cache/lfd}
requirements="$root/python/requirements.txt"

command -v "$python" >/dev/null || { echo "setup: $python not found; install Python 3.11 or set PYTHON" >&2; exit 1; }
version=$("$python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
key=$( (grep -v '^[[:space:]]*\(#\|$\)' "$requirements"; echo "$version") | sha256sum | cut -c1-16)
venv="$cache/venv-$key"

mkdir -p "$cache"
# One installer at a time per environment: clones and CI runs share the cache.
exec 9>"$venv.lock"
flock 9
if [ ! -f "$venv/.complete" ]; then
    echo "setup: creating the Python environment in $venv (torch, pybullet, rerun-sdk: several minutes, about 6 GB)"
    rm -rf "$venv"
    "$python" -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --upgrade pip
    "$venv/bin/python" -m pip install --quiet -r "$requirements"
    touch "$venv/.complete"
fi
# libtorch for tch, at a path that does not name the Python version (.cargo/config.toml).
torch_dir=$("$venv/bin/python" -c 'import os, torch; print(os.path.dirname(torch.__file__))') ||
    { echo "setup: torch does not import in $venv; remove that directory and run make setup again" >&2; exit 1; }
ln -sfn "$torch_dir" "$venv/libtorch"
flock -u 9

if [ -L "$root/.venv" ] || [ ! -e "$root/.venv" ]; then
    ln -sfn "$venv" "$root/.venv"
elif [ "$(readlink -f "$root/.venv")" != "$(readlink -f "$venv")" ]; then
    echo "setup: $root/.venv exists and is not a link to $venv; remove it to use the shared environment" >&2
    exit 1
fi
echo "setup: .venv -> $venv"
