#!/usr/bin/env bash
# The whole test suite, from a fresh clone: makes .venv if needed, then runs pytest.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
bash "$here/bootstrap.sh"
source "$here/env.sh"
cd "$root"
exec python -m pytest -q "$@"
