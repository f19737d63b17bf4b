#!/usr/bin/env bash
# The project's test command (README): lint, type-check the pure models, run the test suite.
# Expects the environment of scripts/env.sh (bin/hil test sets it up).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MPLBACKEND=Agg
echo "== ruff"
python -m ruff check .
echo "== mypy (pure models)"
python -m mypy src/hil_common/hil_common/config.py src/hil_common/hil_common/errors.py src/hil_drivers/hil_drivers \
  src/hil_dynamics/hil_dynamics/models src/hil_sensors/hil_sensors/models \
  src/hil_faults/hil_faults/models src/hil_adapter_bridge/hil_adapter_bridge/chips \
  src/hil_autopilot/hil_autopilot/models src/hil_campaigns/hil_campaigns/campaign.py
echo "== pytest"
python -m pytest -q -rs "$@"
