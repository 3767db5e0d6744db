#!/usr/bin/env bash
# Python venv at .venv with the packages the cross-language tests use:
# iceoryx2 (the Python plant), mcap (independent MCAP reader), jsonschema,
# and this repository's plant package (python/, minmax_mpc_plant).
set -euo pipefail
cd "$(dirname "$0")/../.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
if ! .venv/bin/python -c "import iceoryx2, mcap, jsonschema" >/dev/null 2>&1; then
  .venv/bin/pip install --quiet --disable-pip-version-check -r .ci/requirements.txt
fi
# Always reinstall the package: it is small, and a stale copy must not
# outlive a change in python/ (its build backend is in-tree: no download).
.venv/bin/pip install --quiet --disable-pip-version-check --no-deps --force-reinstall ./python
.venv/bin/python -c "import minmax_mpc_plant"
