#!/usr/bin/env bash
# The host figures of issue 21, printed one per line (docs/performance.md, "The host at
# memory speed, second pass"):
#
#   scripts/host-bench.sh [--bin PATH] [--repeats N] [--threads "1 2"] [--million]
#                         [--population N] [--genes G] [--head H]
#
# For each thread count (RAYON_NUM_THREADS; "" is rayon's default), runs
# `bench --backend cpu --population N --genes G --head H --json` N times (default 3) and
# prints the median of each host figure: GEP and clonal µs per drone (clonal's per
# evaluated drone), the copy floor per population drone and the ratios, where the binary
# reports them. With --million, also runs
# `run --population 1000000 --generations 3 --backend cpu --checkpoint-every 1` and prints
# each generation's timings.csv row, the share of host time and the summary's elapsed_s
# beside evaluation_s + host_s. The load average is printed beside every figure: on a
# shared machine the wall-clock figures move with it.
set -euo pipefail
bin=target/release/immunooptidrone
repeats=3
threads="1 2"
million=0
pop=100000
genes=30
head=5
while [ $# -gt 0 ]; do
    case "$1" in
        --bin) bin=$2; shift 2 ;;
        --repeats) repeats=$2; shift 2 ;;
        --threads) threads=$2; shift 2 ;;
        --million) million=1; shift ;;
        --population) pop=$2; shift 2 ;;
        --genes) genes=$2; shift 2 ;;
        --head) head=$2; shift 2 ;;
        *) echo "unknown argument $1" >&2; exit 2 ;;
    esac
done
[ -x "$bin" ] || { echo "no binary at $bin (cargo build --release)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
load() { cut -d' ' -f1-3 /proc/loadavg; }

for t in $threads; do
    for i in $(seq "$repeats"); do
        if [ -n "$t" ]; then
            RAYON_NUM_THREADS=$t "$bin" bench --backend cpu --population "$pop" --genes "$genes" \
                --head "$head" --repeats 1 --json >"$tmp/b$t-$i.json" 2>/dev/null
        else
            "$bin" bench --backend cpu --population "$pop" --genes "$genes" --head "$head" \
                --repeats 1 --json >"$tmp/b$t-$i.json" 2>/dev/null
        fi
    done
    python3 - "$tmp" "$t" "$repeats" "$(load)" <<'EOF'
import json, statistics, sys
tmp, t, n, load = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
rows = {}
for i in range(1, n + 1):
    for h in json.load(open(f"{tmp}/b{t}-{i}.json"))["host"]:
        for k, v in h.items():
            if isinstance(v, (int, float)):
                rows.setdefault((h["algorithm"], k), []).append(v)
for (alg, k), vs in sorted(rows.items()):
    print(f"threads={t or 'default'} {alg} {k} median={statistics.median(vs):.3f} "
          f"all={','.join(f'{v:.3f}' for v in vs)} load={load}")
EOF
done

if [ "$million" = 1 ]; then
    d="$tmp/million"
    "$bin" run --population 1000000 --generations 3 --backend cpu --checkpoint-every 1 \
        --out "$d" --no-plots --quiet --json >"$tmp/run.json" 2>/dev/null
    echo "million-run load=$(load)"
    cat "$d/timings.csv"
    python3 - "$d" <<'EOF'
import csv, json, sys
d = sys.argv[1]
rows = list(csv.DictReader(open(f"{d}/timings.csv")))
ev = ho = 0.0
for r in rows:
    e, h = float(r["evaluation_s"]), float(r["host_s"])
    ev, ho = ev + e, ho + h
    print(f"generation {r['generation']}: host share {h / (e + h):.3f}")
s = json.load(open(f"{d}/summary.json"))
print(f"elapsed_s={s.get('elapsed_s')} evaluation_s+host_s={ev + ho:.2f}")
EOF
fi
