#!/usr/bin/env bash
# The test suite: sets this machine up if needed, lints with ruff, builds the docs, then runs pytest.
# Arguments go to pytest:  scripts/test.sh -k geometry
set -euo pipefail
# the tests of the Cycles backend run too: its environment is made if missing
# Debian's Chromium for the tuner's browser test (tests/tune/test_browser.py, Playwright)
RASTERGEN_EXTRAS="test,docs" RASTERGEN_CYCLES="${RASTERGEN_CYCLES:-1}" \
    RASTERGEN_SYSTEM_EXTRA="chromium" source "$(dirname "$0")/bootstrap.sh"
echo "== ruff" >&2
ruff check rastergen tools tests
ruff format --check rastergen tools tests
echo "== import-linter (layers)" >&2
lint-imports --no-cache
echo "== mypy" >&2
mypy
echo "== mkdocs" >&2
# not --quiet: it hides the warnings that --strict turns into a failure (mkdocs 1.6)
site="$(mktemp -d)"
NO_MKDOCS_2_WARNING=1 mkdocs build --strict --site-dir "$site" 2>&1 | { grep -v '^INFO' || true; } >&2
rm -rf "$site"
echo "== pytest" >&2
exec python -m pytest "$@"
