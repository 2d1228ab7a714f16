#!/usr/bin/env bash
# The test suite: sets this machine up if needed, lints with ruff, then runs pytest.
# Arguments go to pytest:  scripts/test.sh -k geometry
set -euo pipefail
RASTERGEN_EXTRAS="test" source "$(dirname "$0")/bootstrap.sh"
echo "== ruff" >&2
ruff check rastergen tools tests
ruff format --check rastergen tools tests
echo "== pytest" >&2
exec python -m pytest "$@"
