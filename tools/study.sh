#!/usr/bin/env bash
# `make study`: the paper's study at a reduced length (Secs. V.A-D).
#  1. hard spheres: theta sweep 12 ... 15 deg (steady window of Fig. 4), one ED run each;
#  2. soft spheres at theta = 14.5: k = 2e4, 2e5, 2e6 under yade-batch (Figs. 5-11);
#  3. continuum solutions (jr85, jenkins2007, gd99) with the hard run's measured base;
#  4. two reports: the theta sweep (KE and classification), and hard vs soft vs continuum at 14.5.
# Hours, not minutes, on 2 cores: the k = 2e6 soft run dominates. Override lengths with STUDY_*.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
OUT=${STUDY_OUT:-out/study}
# hard runs average over [40, 100] (the demo's window): below 15 deg most realisations freeze
# their bottom layer and are stopped by inelastic collapse between t = 30 and 140 (README
# findings), so the paper's [100, ...] window would leave most of the sweep without profiles
T_AVG=${STUDY_T_AVG:-40}; T_END=${STUDY_T_END:-100}
SOFT_T_AVG=${STUDY_SOFT_T_AVG:-100}; SOFT_T_END=${STUDY_SOFT_T_END:-200}
THETAS=${STUDY_THETAS:-"12 12.5 13 13.5 14 14.5 15"}
KS=${STUDY_KS:-"2e4 2e5 2e6"}
JOBS=${STUDY_JOBS:-2}
mkdir -p "$OUT/hard" "$OUT/soft" "$OUT/continuum"
t0=$(date +%s)
step() { printf '\n== [%5ds] %s\n' $(( $(date +%s) - t0 )) "$*" >&2; }

step "hard theta sweep: $THETAS (averaging [$T_AVG, $T_END])"
for th in $THETAS; do
  ed_c/edchute --theta "$th" --t-avg-start "$T_AVG" --t-end "$T_END" \
    --out "$OUT/hard/hard_theta$th.h5" --overwrite &
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do sleep 1; done
done
wait

step "soft k sweep at theta = 14.5: $KS (averaging [$SOFT_T_AVG, $SOFT_T_END]) under yade-batch"
table="$OUT/soft/study.table"
{ echo "description theta k t_avg_start t_end out"
  for k in $KS; do
    echo "k$k 14.5 $k $SOFT_T_AVG $SOFT_T_END '$OUT/soft/soft_k$k.h5'"
  done; } > "$table"
yade-batch -j "$JOBS" --job-threads 1 --log "$OUT/soft/@.log" "$table" yade_scripts/chute.py
for k in $KS; do
  $PY -m analysis profiles "$OUT/soft/soft_k$k.h5" -o "$OUT/soft/prof_k$k.h5"
done

step "continuum closures with the hard run's measured base (theta = 14.5)"
for c in jr85 jenkins2007 gd99; do
  $PY -m continuum solve --from-profile "$OUT/hard/hard_theta14.5.h5" --closure "$c" \
    --base-bc measured -o "$OUT/continuum/$c.h5" \
    || echo "study: continuum $c found no steady solution (see message above)" >&2
done

step "reports"
# shellcheck disable=SC2046
$PY -m analysis report $(printf '%s\n' "$OUT"/hard/hard_theta*.h5 | sort -V) -o "$OUT/report_theta_sweep"
$PY -m analysis report "$OUT/hard/hard_theta14.5.h5" "$OUT"/soft/prof_k*.h5 \
  "$OUT"/continuum/*.h5 -o "$OUT/report"
step "done"
echo "reports: $(realpath "$OUT/report/index.html") and $(realpath "$OUT/report_theta_sweep/index.html")"
