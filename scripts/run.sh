#!/usr/bin/env bash
# The main job on the bundled default config: sets this machine up if needed, then
#   rastergen building configs/default.yaml --out out/default
# Other arguments are passed on:  scripts/run.sh configs/buildings/narrow-2.yaml --out out/n2
set -euo pipefail
RASTERGEN_EXTRAS="" source "$(dirname "$0")/bootstrap.sh"
if [ "$#" -eq 0 ]; then
    set -- configs/default.yaml --out out/default
fi
exec rastergen building "$@"
