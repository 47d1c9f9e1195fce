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
# Hard spheres at 14.5 deg flow steadily (KE ~ 6.6, 0.2-0.3 % forced-elastic) until the bottom
# layer crystallises into the base pockets and the TC model stalls (ed_c/README.md): with seed 2
# that happens after t ~ 100, with seed 1 already at t ~ 40; the demo averages seed 2 over [40, 100].
HARD_SEED=${DEMO_HARD_SEED:-2}
HARD_T_AVG=${DEMO_HARD_T_AVG:-40}; HARD_T_END=${DEMO_HARD_T_END:-100}
SOFT_K=${DEMO_SOFT_K:-2e5}
SOFT_T_AVG=${DEMO_SOFT_T_AVG:-40};  SOFT_T_END=${DEMO_SOFT_T_END:-70}
mkdir -p "$OUT"
t0=$(date +%s)
step() { printf '\n== [%4ds] %s\n' $(( $(date +%s) - t0 )) "$*" >&2; }

step "hard spheres (ed_c/edchute): theta=$THETA, seed $HARD_SEED, averaging [$HARD_T_AVG, $HARD_T_END]"
rc=0
ed_c/edchute --theta "$THETA" --seed "$HARD_SEED" --t-avg-start "$HARD_T_AVG" \
  --t-end "$HARD_T_END" --out "$OUT/hard.h5" --overwrite || rc=$?
if [ "$rc" = 3 ]; then
  echo "demo: the hard run stopped at inelastic collapse; its file is valid (complete = 0) and is used as is" >&2
elif [ "$rc" != 0 ]; then
  exit "$rc"
fi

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
echo "report: $(realpath "$OUT/report/index.html")"
