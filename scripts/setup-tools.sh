#!/usr/bin/env bash
# Installs the system tools the tests drive: tmux (the recorder's end-to-end test runs
# it in a real terminal). Idempotent: nothing happens when it is there.
set -euo pipefail

command -v tmux >/dev/null && exit 0
echo "setup: installing tmux (for the terminal recorder's end-to-end test)"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
if command -v apt-get >/dev/null; then
    $sudo apt-get update -qq && $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq tmux >/dev/null
elif command -v dnf >/dev/null; then
    $sudo dnf install -y -q tmux
else
    echo "setup: tmux not found and no apt-get or dnf to install it; install tmux" >&2
    exit 1
fi
command -v tmux >/dev/null || { echo "setup: tmux did not install" >&2; exit 1; }
