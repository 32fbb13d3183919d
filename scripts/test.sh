#!/usr/bin/env bash
# Set up (idempotent) and run every test: each backend (Serial, OpenMP with 1 and 2 threads).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh" --tests
exec ctest --test-dir "$ROOT/build" --output-on-failure "$@"
