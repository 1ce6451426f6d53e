#!/usr/bin/env bash
# A new user's first command: set everything up, then run the main job on the bundled default.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
VENV="${VENV:-.venv}"
OUT="${OUT:-out}"
mkdir -p "$OUT"
"$VENV/bin/floating-body" rao --database config/crane_barge.npz --heading 90 \
  --omega-min 0.2 --omega-max 1.5 --omega-step 0.02 --params config/params.yaml \
  --csv "$OUT/rao.csv" --plot "$OUT/rao.png"
echo "figures and tables are in $OUT/"
