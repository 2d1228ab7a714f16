#!/usr/bin/env bash
# The test suite: sets this machine up if needed, lints with ruff, then runs pytest.
# Arguments go to pytest:  scripts/test.sh -k geometry
set -euo pipefail
# the tests of the Cycles backend run too: its environment is made if missing
RASTERGEN_EXTRAS="test" RASTERGEN_CYCLES="${RASTERGEN_CYCLES:-1}" source "$(dirname "$0")/bootstrap.sh"
echo "== ruff" >&2
ruff check rastergen tools tests
ruff format --check rastergen tools tests
echo "== pytest" >&2
exec python -m pytest "$@"
