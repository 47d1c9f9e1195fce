#!/usr/bin/env bash
# Speed figures of edchute on this machine, single thread (make -C ed_c bench).  Not a test.
# The machine may be shared: every case runs BENCH_ROUNDS times (default 3), interleaved, and
# the median and the best are printed, with the issue's targets for the box at nu = 0.5
# (1 M collisions/s) and the chute (0.5 M collisions/s).
set -euo pipefail
cd "$(dirname "$0")"
exe=./edchute
rounds=${BENCH_ROUNDS:-3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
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
echo "edchute benchmark ($(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)), single thread, $rounds rounds, load average $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq "$rounds"); do
    for c in 0 1 2 3; do
        # shellcheck disable=SC2046
        line=$("$exe" --out "$tmp/run.h5" --overwrite $(opts $c) 2>&1 | grep "edchute: done")
        sed -E 's/.*window: ([0-9.e+]+) collisions\/s, ([0-9.e+]+) events\/s.*/\1 \2/' <<<"$line" >>"$tmp/case$c"
    done
done
for c in 0 1 2 3; do
    sort -g "$tmp/case$c" | awk -v label="${labels[$c]}" -v target="${targets[$c]}" '
        { coll[NR] = $1; ev[NR] = $2 }
        END {
            m = int((NR + 1) / 2)
            printf "%-46s median %9.0f best %9.0f collisions/s   (%8.0f events/s at the median)", label, coll[m], coll[NR], ev[m]
            if (target > 0) printf "   target %.1f M: %s", target / 1e6, (coll[m] >= target ? "met" : "NOT met")
            printf "\n"
        }'
done
