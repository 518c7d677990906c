#!/usr/bin/env bash
# What the checks need beyond a Rust toolchain, installed from Debian's
# packages when missing (as root, or through sudo): python3-venv, node and
# npm, chromium (the viewer's end-to-end test), postgresql (the run store's
# tests start their own server) and prometheus (its promtool checks
# /metrics). scripts/test.sh runs it first; with nothing missing it does
# nothing. The PyPI and npm packages are installed by scripts/test.sh into
# .venv, .venv-client and tests/e2e/node_modules.
set -euo pipefail

if command -v rustup >/dev/null 2>&1; then
    rustup component add rustfmt clippy >/dev/null 2>&1 || true
fi
command -v cargo >/dev/null 2>&1 || { echo "install-deps.sh: a Rust toolchain (cargo) is required: https://rustup.rs" >&2; exit 1; }

missing=()
command -v python3 >/dev/null 2>&1 || missing+=(python3)
# python3 -m venv needs ensurepip; Debian's own python3 ships it separately.
python3 -c 'import ensurepip, venv' >/dev/null 2>&1 || missing+=(python3-venv)
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || missing+=(postgresql)
command -v promtool >/dev/null 2>&1 || missing+=(prometheus)
command -v curl >/dev/null 2>&1 || missing+=(curl)
[[ ${#missing[@]} -eq 0 ]] && exit 0

if [[ $(id -u) -eq 0 ]]; then
    sudo=()
elif command -v sudo >/dev/null 2>&1; then
    sudo=(sudo)
else
    echo "install-deps.sh: missing ${missing[*]}; install them (apt-get install ${missing[*]}) or run as root" >&2
    exit 1
fi
command -v apt-get >/dev/null 2>&1 || { echo "install-deps.sh: missing ${missing[*]}, and no apt-get to install them with" >&2; exit 1; }
echo "install-deps.sh: installing ${missing[*]}"
"${sudo[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq "${missing[@]}"
