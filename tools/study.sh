#!/usr/bin/env bash
# `make study`: the paper's study, each run to its own steady state (docs/data-format.md §4).
#  1. the hard steady window: scan + bisection of both edges from the energetic start, over seeds
#     (python -m analysis window --model hard);
#  2. the continuum's predictive-wall (Johnson-Jackson) existence range on the same theta axis;
#  3. soft spheres warm-started (--init) from the hard steady states at the hard window's lower
#     edge, centre and upper edge, for each k (python -m analysis window --model soft);
#  4. the continuum closures with the measured base of the hard run at the window centre;
#  5. the report: the window figure, the two basins, hard vs soft vs continuum at the centre.
# Hours on 2 cores: the soft runs dominate. Shorten with STUDY_* (e.g. STUDY_KS="2e5").
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
OUT=${STUDY_OUT:-out/study}
RANGE=${STUDY_THETA_RANGE:-"12 15"}
SEEDS=${STUDY_SEEDS:-2}
KS=${STUDY_KS:-"2e5 2e6"}
SOFT_ARGS=${STUDY_SOFT_ARGS:-"--steady-window 100 --block-length 20"}
JOBS=${STUDY_JOBS:-2}
mkdir -p "$OUT"
t0=$(date +%s)
step() { printf '\n== [%5ds] %s\n' $(( $(date +%s) - t0 )) "$*" >&2; }

step "hard steady window: theta in [$RANGE], $SEEDS seeds, edges to +-0.1 deg"
# shellcheck disable=SC2086
$PY -m analysis window --model hard --theta-range $RANGE --seeds "$SEEDS" --jobs "$JOBS" -o "$OUT/window"

step "continuum: where the predictive-wall solution exists (theta 10-25)"
$PY -m analysis window --model continuum --theta-range 10 25 --step 1 -o "$OUT/window"

for k in $KS; do
  step "soft k=$k, warm-started at the hard window's edges and centre ($SOFT_ARGS)"
  $PY -m analysis window --model soft --k "$k" --hard "$OUT/window/window_hard.json" --jobs "$JOBS" \
    --run-args "$SOFT_ARGS" -o "$OUT/window"
done

step "profiles and continuum at the hard window's centre"
centre=$($PY - "$OUT/window/window_hard.json" <<'PYEOF'
import json, sys
r = json.load(open(sys.argv[1]))
lo, hi = r["lower"][1], r["upper"][0]
st = [p for p in r["points"] if p["cls"] == "steady" and p["seed"] == 1]
c = 0.5 * (lo + hi)
print(min(st, key=lambda p: abs(p["theta"] - c))["path"])
PYEOF
)
profs=("$centre")
for f in "$OUT"/window/runs/soft_k*.h5; do
  [ -f "$f" ] || continue
  $PY -m analysis profiles "$f" -o "${f%.h5}_prof.h5" && profs+=("${f%.h5}_prof.h5") || true
done
for c in jr85 jenkins2007 gd99; do
  $PY -m continuum solve --from-profile "$centre" --closure "$c" --base-bc measured -o "$OUT/continuum_$c.h5" \
    && profs+=("$OUT/continuum_$c.h5") || echo "study: continuum $c found no steady solution (see above)" >&2
done
theta=$($PY -c "import h5py,sys; print(h5py.File(sys.argv[1],'r').attrs['theta_deg'])" "$centre")
ed_c/edchute --theta "$theta" --spin-up-ke 0 --t-start 10 --until-steady --t-max 1000 --quiet \
  --out "$OUT/hard_dense.h5" --overwrite || true

step "report"
$PY -m analysis report "${profs[@]}" --window "$OUT"/window/window_*.json \
  --basins "$OUT/hard_dense.h5" "$centre" -o "$OUT/report"
step "done"
echo "report: $(realpath "$OUT/report/index.html")"
