#!/usr/bin/env bash
# The whole check of the crate, run from the repository root:
#
#   scripts/test.sh                    fmt, clippy, tests, the trajectory check,
#                                      the Python client's tests and notebooks,
#                                      schemathesis on the REST API, promtool
#                                      on a live server's /metrics,
#                                      then the viewer's end-to-end test
#   scripts/test.sh --trajectory-only  only the trajectory check
#
# The trajectory check runs a short example and reads its trajectory.xyz
# with OVITO and ASE (scripts/check_trajectory.py), and a short mesh run's
# caches with usd-core, trimesh and the glTF validator, from a virtual
# environment in .venv that this script creates and fills when needed.
# PYTHON picks the interpreter that creates .venv (default python3).
#
# The viewer's end-to-end test (tests/e2e/viewer.test.mjs) drives the
# browser viewer in headless Debian chromium (/usr/bin/chromium, or
# CHROMIUM) through playwright-core, installed into tests/e2e/node_modules
# by npm ci; it needs node (20 or later) and npm.
set -euo pipefail

if [[ ! -f Cargo.toml || ! -f scripts/check_trajectory.py ]]; then
    echo "scripts/test.sh: run me from the repository root" >&2
    exit 2
fi

lint_and_test=1
case "${1:-}" in
    "") ;;
    --trajectory-only) lint_and_test=0 ;;
    *)
        echo "usage: scripts/test.sh [--trajectory-only]" >&2
        exit 2
        ;;
esac

step() { printf '\n== %s\n' "$*"; }

# (0) Debian packages the checks need, when missing (scripts/install-deps.sh).
bash scripts/install-deps.sh

# (a) Python environment with OVITO and ASE.
venv=.venv
py="$venv/bin/python"
if [[ ! -x "$py" ]]; then
    step "creating $venv"
    "${PYTHON:-python3}" -m venv "$venv"
fi
if ! "$py" -c 'import ovito, ase, pxr, trimesh' >/dev/null 2>&1; then
    step "installing ovito, ase, usd-core and trimesh into $venv"
    "$py" -m pip install --quiet --disable-pip-version-check --upgrade pip
    "$py" -m pip install --quiet --disable-pip-version-check ovito ase usd-core trimesh
fi

# (b) Formatting, lints, tests.
if [[ $lint_and_test == 1 ]]; then
    step "cargo fmt --check"
    cargo fmt --check
    step "cargo clippy --all-targets -- -D warnings"
    cargo clippy --all-targets -- -D warnings
    step "cargo test"
    cargo test
fi

# (c) A short run, read back by OVITO and ASE.
# `cargo test` has just built target/debug/telar for the integration tests.
if [[ $lint_and_test == 0 || ! -x target/debug/telar ]]; then
    step "cargo build"
    cargo build
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$py" - examples/two-corners.json "$tmp/spec.json" <<'EOF'
import json, sys
spec = json.load(open(sys.argv[1]))
spec.setdefault("run", {}).update(duration=0.05, record_interval=0.01)
json.dump(spec, open(sys.argv[2], "w"), indent=2)
EOF
step "telar run (examples/two-corners.json, run.duration 0.05 s, record_interval 0.01 s)"
target/debug/telar run "$tmp/spec.json" --out "$tmp/out" --quiet
step "scripts/check_trajectory.py"
"$py" scripts/check_trajectory.py "$tmp/out"

# (c2) A mesh's caches, opened by usd-core and trimesh (scripts/
# check_mesh_cache.py) and the Khronos glTF validator (tests/e2e/
# validate_glb.mjs; gltf-validator comes with the viewer's npm packages).
step "telar run (examples/disc-over-sphere.json, 0.1 s) --format usda,glb,obj"
"$py" - examples/disc-over-sphere.json "$tmp/mesh.json" <<'EOF'
import json, sys
spec = json.load(open(sys.argv[1]))
spec["run"].update(duration=0.1, record_interval=0.01)
json.dump(spec, open(sys.argv[2], "w"), indent=2)
EOF
target/debug/telar run "$tmp/mesh.json" --out "$tmp/mesh" --quiet --format usda,glb,obj
step "scripts/check_mesh_cache.py"
"$py" scripts/check_mesh_cache.py "$tmp/mesh"
(cd tests/e2e && npm ci --no-audit --no-fund)
# The stream's contract, api/asyncapi.yaml, through the AsyncAPI parser
# (the Python client's tests check the server's messages against it).
step "AsyncAPI parser: api/asyncapi.yaml"
node tests/e2e/validate_asyncapi.mjs
step "gltf-validator cloth.glb"
node tests/e2e/validate_glb.mjs "$tmp/mesh/cloth.glb" 331

# (c3) The Python client (clients/python), installed into a fresh virtual
# environment as a user would (pip install ./clients/python), its tests
# against a real `telar serve` of the build they start themselves.
if [[ $lint_and_test == 1 ]]; then
    step "Python client: pip install './clients/python[test,notebooks]' into a fresh .venv-client; pytest"
    rm -rf .venv-client
    "${PYTHON:-python3}" -m venv .venv-client
    .venv-client/bin/pip install --quiet --disable-pip-version-check './clients/python[test,notebooks]'
    TELAR_BIN="$PWD/target/debug/telar" .venv-client/bin/python -m pytest -q -p no:cacheprovider clients/python/tests
    # The notebooks (examples/notebooks), executed against a server of
    # their own; the executed notebooks and their plots go to out/notebooks.
    step "notebooks: scripts/run_notebooks.py out/notebooks"
    TELAR_BIN="$PWD/target/debug/telar" .venv-client/bin/python scripts/run_notebooks.py out/notebooks
fi

# (c3b) The REST API fuzzed against api/openapi.yaml by schemathesis
# (scripts/api_fuzz.py; Python 3.11 or later), a server of its own in each
# of its two modes (no auth, tokens), bounded to about 45 s: no 5xx, every
# answer as documented.
if [[ $lint_and_test == 1 ]]; then
    step "schemathesis: scripts/api_fuzz.py --budget 45"
    .venv-client/bin/pip install --quiet --disable-pip-version-check -r scripts/api_fuzz-requirements.txt
    TELAR_BIN="$PWD/target/debug/telar" .venv-client/bin/python scripts/api_fuzz.py --budget 45 --report-dir out/api-fuzz
fi

# (c4) A live server's /metrics after a short load, checked by Prometheus's
# promtool (Debian's prometheus package) and for its histograms.
if [[ $lint_and_test == 1 ]]; then
    step "scripts/check_metrics.sh (promtool check metrics on a live server)"
    bash scripts/check_metrics.sh target/debug/telar
fi

# (c5) The presets' realtime margins (tests/e2e/preset-margins.mjs), run on
# the debug build only to keep the script working: it asserts no speed
# here (the figures that count are a release build's, docs/speed.md).
if [[ $lint_and_test == 1 ]]; then
    step "tests/e2e/preset-margins.mjs (every preset accepted; debug figures)"
    TELAR_BIN=target/debug/telar node tests/e2e/preset-margins.mjs
fi

# (d) The browser viewer, end to end, against the server just built.
if [[ $lint_and_test == 1 ]]; then
    step "viewer end-to-end test (tests/e2e, headless chromium)"
    TELAR_BIN=target/debug/telar node --test tests/e2e/lod.test.mjs tests/e2e/region.test.mjs tests/e2e/charts.test.mjs tests/e2e/frame_codec.test.mjs tests/e2e/viewer.test.mjs tests/e2e/auth.test.mjs tests/e2e/mesh.test.mjs
fi
