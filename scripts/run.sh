#!/usr/bin/env bash
# The main job on the bundled quickstart config: sets this machine up if needed, then
#   rastergen generate configs/quickstart.yaml --out out/quickstart --resume
# (a second run finds the dataset complete and stops)
# Other arguments are passed on:  scripts/run.sh configs/quakecity.yaml --out out/qc --resume
set -euo pipefail
RASTERGEN_EXTRAS="" source "$(dirname "$0")/bootstrap.sh"
if [ "$#" -eq 0 ]; then
    set -- configs/quickstart.yaml --out out/quickstart --resume
fi
exec rastergen generate "$@"
