#!/usr/bin/env bash
# Creates benches/peers/.venv with do-mpc (CasADi + IPOPT) for the peer
# comparison. Needs only PyPI. Not run by CI.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
python3 -m venv "$here/.venv"
"$here/.venv/bin/pip" install --quiet --upgrade pip
"$here/.venv/bin/pip" install --quiet -r "$here/requirements.txt"
"$here/.venv/bin/python" -c "import do_mpc, casadi; print('do-mpc', do_mpc.__version__, 'casadi', casadi.__version__)"
