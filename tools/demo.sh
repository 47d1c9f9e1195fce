#!/usr/bin/env bash
# The main job (`make demo`): a small but real study on the paper's scene at theta = 14.5 deg,
# e = 0.9 — a hard-sphere ED run, a soft YADE run, their profiles, a continuum solution with the
# hard run's measured base conditions, and the validation report.
# Durations are in the paper's time units sqrt(d/g); override with DEMO_* environment variables.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
OUT=${DEMO_OUT:-out/demo}
THETA=${DEMO_THETA:-14.5}
HARD_T_AVG=${DEMO_HARD_T_AVG:-100}; HARD_T_END=${DEMO_HARD_T_END:-300}
SOFT_K=${DEMO_SOFT_K:-2e5}
SOFT_T_AVG=${DEMO_SOFT_T_AVG:-40};  SOFT_T_END=${DEMO_SOFT_T_END:-70}
mkdir -p "$OUT"
t0=$(date +%s)
step() { printf '\n== [%4ds] %s\n' $(( $(date +%s) - t0 )) "$*" >&2; }

step "hard spheres (ed_c/edchute): theta=$THETA, averaging [$HARD_T_AVG, $HARD_T_END]"
ed_c/edchute --theta "$THETA" --t-avg-start "$HARD_T_AVG" --t-end "$HARD_T_END" \
  --out "$OUT/hard.h5" --overwrite

step "soft spheres (YADE): k=$SOFT_K, theta=$THETA, averaging [$SOFT_T_AVG, $SOFT_T_END]"
yade -n -x yade_scripts/chute.py --theta "$THETA" --k "$SOFT_K" \
  --t-avg-start "$SOFT_T_AVG" --t-end "$SOFT_T_END" --out "$OUT/soft_run.h5" --overwrite

step "soft profiles (analysis)"
$PY -m analysis profiles "$OUT/soft_run.h5" -o "$OUT/soft.h5"

step "continuum (JR85) with the hard run's measured base slip and temperature"
$PY -m continuum solve --from-profile "$OUT/hard.h5" --closure jr85 --base-bc measured \
  -o "$OUT/continuum.h5" --plot "$OUT/continuum.png"

step "validation report"
$PY -m analysis report "$OUT/hard.h5" "$OUT/soft.h5" "$OUT/continuum.h5" -o "$OUT/report"

step "done"
echo "report: $(pwd)/$OUT/report/index.html"
