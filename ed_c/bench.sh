#!/usr/bin/env bash
# Speed figures of edchute on this machine, single thread (make -C ed_c bench).  Not a test.
set -euo pipefail
cd "$(dirname "$0")"
exe=./edchute
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rate() {   # args: label, edchute options...
    local label=$1; shift
    local line
    line=$("$exe" --out "$tmp/run.h5" --overwrite "$@" 2>&1 | grep "edchute: done")
    local coll ev
    coll=$(sed -E 's/.*window: ([0-9.e+]+) collisions\/s.*/\1/' <<<"$line")
    ev=$(sed -E 's/.*collisions\/s, ([0-9.e+]+) events\/s.*/\1/' <<<"$line")
    printf '%-46s %12.0f collisions/s %12.0f events/s\n' "$label" "$coll" "$ev"
}
echo "edchute benchmark ($(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)), single thread"
for nu in 0.3 0.4 0.5; do
    case $nu in 0.3) te=150;; 0.4) te=80;; 0.5) te=45;; esac
    rate "elastic box N=1372 nu=$nu (after t=5)" --geometry box --n 1372 --nu "$nu" --e 1 \
        --t-avg-start 5 --t-end "$te" --dt-sample 1 --n-blocks 2 --checkpoint-every 1000
done
rate "chute 972 spheres theta=14.5, t in [20, 40]" --t-avg-start 20 --t-end 40 --checkpoint-every 10
