#!/usr/bin/env bash
# Installs headless Chromium (Debian's `chromium` package, /usr/bin/chromium) for the browser
# tests (tests/test_browser.py), which screenshot the live Meshcat page and a recorded replay.
#
#     scripts/install_chromium.sh     # as root (or with password-less sudo); ~15 s, idempotent
#
# Does nothing when /usr/bin/chromium exists. Exits 0 once Chromium is installed and 1 with a
# one-line reason when it cannot be installed here (no apt-get, not root, no network); `make
# test` carries on then, and the browser tests fail with a message pointing back here.
set -euo pipefail

CHROMIUM=/usr/bin/chromium

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
    sed -n '2,9s/^# \{0,1\}//p' "$0"
    exit 0
fi

if [[ -x "$CHROMIUM" ]]; then
    exit 0
fi

fail() {
    echo "install_chromium.sh: $*; the browser tests will fail until $CHROMIUM exists" >&2
    exit 1
}

command -v apt-get >/dev/null 2>&1 || fail "apt-get not found (not a Debian/Ubuntu machine)"

if [[ $EUID -eq 0 ]]; then
    as_root=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    as_root=(sudo -n)
else
    fail "must run as root (or with password-less sudo) to apt-get install chromium"
fi

echo "install_chromium.sh: installing Debian's chromium for the browser tests ..." >&2
start=$SECONDS
log=$(mktemp)
trap 'rm -f "$log"' EXIT

# Runs one apt-get step as root; its chatter goes to the log, shown only if the step fails.
run() {
    if ! "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive "$@" >"$log" 2>&1; then
        tail -n 5 "$log" >&2
        fail "'$*' failed"
    fi
}

run apt-get update -qq
run apt-get install -y -qq --no-install-recommends chromium
[[ -x "$CHROMIUM" ]] || fail "chromium was installed but $CHROMIUM is missing"
echo "install_chromium.sh: $("$CHROMIUM" --version 2>/dev/null) in $((SECONDS - start)) s" >&2
