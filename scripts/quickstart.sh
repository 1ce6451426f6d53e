#!/usr/bin/env bash
# A new user's first command: set everything up, then run the main job on the bundled default:
# the bundled 20-minute JONSWAP sea (Hs 2 m, Tp 9 s, beam) replayed through the crane-barge
# model (the node's own code path), then the figures of its predictions against the truth.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
VENV="${VENV:-.venv}"
OUT="${OUT:-out}"
mkdir -p "$OUT"
rm -rf "$OUT/replay_jonswap_beam" "$OUT/figures"
# one prediction every 10 s for the figures (the default bag keeps one a minute: the skill table would
# rest on 15 predictions and the time series would show two)
"$VENV/bin/floating-body" replay bags/jonswap_beam --params config/params.yaml --output "$OUT/replay_jonswap_beam" \
  --set record_prediction_period=10
"$VENV/bin/floating-body" plot "$OUT/replay_jonswap_beam" --output "$OUT/figures"
"$VENV/bin/floating-body" rao --heading 90 --omega-min 0.2 --omega-max 1.5 --omega-step 0.02 \
  --params config/params.yaml --csv "$OUT/rao.csv" --plot "$OUT/rao.png" > /dev/null
echo
echo "replayed bag:  $OUT/replay_jonswap_beam/ (open it in Foxglove, or: floating-body play $OUT/replay_jonswap_beam)"
echo "figures:       $OUT/figures/time_series.png, spectra.png, skill.png; table: $OUT/figures/summary.csv"
echo "RAOs:          $OUT/rao.csv, $OUT/rao.png"
