#!/usr/bin/env bash
# Speed figures of edchute on this machine, single thread (make -C ed_c bench).  Not a test.
# The machine may be shared, so every case runs BENCH_ROUNDS times (default 3), interleaved with
# a baseline binary built from git commit BENCH_BASELINE (default: the version before the third
# speed round, see README.md; BENCH_BASELINE= skips it), and the median and best are printed,
# the ratio of medians against the baseline, and the issue's targets for the box at nu = 0.5
# (1 M collisions/s) and the chute (0.5 M collisions/s).
set -euo pipefail
cd "$(dirname "$0")"
exe=./edchute
rounds=${BENCH_ROUNDS:-3}
baseline=${BENCH_BASELINE-31f91f5}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
base=""
if [ -n "$baseline" ]; then
    if git -C .. archive "$baseline" ed_c 2>/dev/null | tar -x -C "$tmp" && make -s -C "$tmp/ed_c" edchute >/dev/null 2>&1; then
        base="$tmp/ed_c/edchute"
    else
        echo "bench: no baseline (cannot build commit $baseline here); absolute figures only" >&2
    fi
fi
labels=("elastic box N=1372 nu=0.3 (after t=5)" "elastic box N=1372 nu=0.4 (after t=5)"
        "elastic box N=1372 nu=0.5 (after t=5)" "chute 972 spheres theta=14.5, t in [20, 40]")
targets=(0 0 1000000 500000)
opts() {   # case index -> edchute options
    case $1 in
        0) echo --geometry box --n 1372 --nu 0.3 --e 1 --t-avg-start 5 --t-end 150 --dt-sample 1 --n-blocks 2 --checkpoint-every 1000;;
        1) echo --geometry box --n 1372 --nu 0.4 --e 1 --t-avg-start 5 --t-end 80 --dt-sample 1 --n-blocks 2 --checkpoint-every 1000;;
        2) echo --geometry box --n 1372 --nu 0.5 --e 1 --t-avg-start 5 --t-end 45 --dt-sample 1 --n-blocks 2 --checkpoint-every 1000;;
        3) echo --t-avg-start 20 --t-end 40 --checkpoint-every 10;;
    esac
}
rate() {   # exe, case -> "collisions/s events/s"
    # shellcheck disable=SC2046
    "$1" --out "$tmp/run.h5" --overwrite $(opts "$2") 2>&1 | grep "edchute: done" |
        sed -E 's/.*window: ([0-9.e+]+) collisions\/s, ([0-9.e+]+) events\/s.*/\1 \2/'
}
median() { sort -g "$1" | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
echo "edchute benchmark ($(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)), single thread, $rounds rounds, load average $(cut -d' ' -f1-3 /proc/loadavg)${base:+, baseline commit $baseline}"
for r in $(seq "$rounds"); do
    for c in 0 1 2 3; do
        rate "$exe" "$c" >>"$tmp/case$c"
        if [ -n "$base" ]; then rate "$base" "$c" >>"$tmp/base$c"; fi
    done
done
for c in 0 1 2 3; do
    ratio=""
    if [ -n "$base" ]; then
        ratio=$(awk -v a="$(median "$tmp/case$c")" -v b="$(median "$tmp/base$c")" 'BEGIN { printf "x%.2f vs baseline", a / b }')
    fi
    sort -g "$tmp/case$c" | awk -v label="${labels[$c]}" -v target="${targets[$c]}" -v ratio="$ratio" '
        { coll[NR] = $1; ev[NR] = $2 }
        END {
            m = int((NR + 1) / 2)
            printf "%-44s median %8.0f best %8.0f collisions/s (%8.0f events/s)", label, coll[m], coll[NR], ev[m]
            if (ratio != "") printf "  %s", ratio
            if (target > 0) printf "  target %.1f M: %s", target / 1e6, (coll[m] >= target ? "met" : "NOT met")
            printf "\n"
        }'
done
