#!/usr/bin/env bash
# The main job on the shipped default configuration (see README "Quick start").
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
bash "$here/bootstrap.sh"
source "$here/env.sh"
cd "$root"
mkdir -p out
exec dogclutch demo --params config/default.yaml --out out "$@"
