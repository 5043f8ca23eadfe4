#!/usr/bin/env bash
# The test command: set up everything, then run the fast suite (pytest; slow tests: -m slow).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
set +e
.venv/bin/python -m pytest -n 2 "$@"
rc=$?
set -e
# pytest exit 5 means no test was collected: that is a failure here, not a pass
if [ $rc -eq 5 ]; then echo "no tests were collected" >&2; exit 1; fi
exit $rc
