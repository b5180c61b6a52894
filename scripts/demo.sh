#!/usr/bin/env bash
# Set up (if needed), then run the main job on the bundled data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/eigenmotion demo "$@"
