#!/usr/bin/env bash
# Benchmarks: `bash tools/bench.sh core|node|stall|control|shift|sweep|soak|lockstep|reject [args]` (bench/bench_NAME.py).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
bash "$here/bootstrap.sh"
source "$here/env.sh"
cd "$root"
what=${1:-core}
shift || true
exec python "bench/bench_$what.py" "$@"
