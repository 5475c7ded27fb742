#!/usr/bin/env bash
# CLONALG's parameter sweep (docs/model.md, "CLONALG", "Tuning and the target"), on seeds
# kept apart from every seed the tool tests on by default (1001-1010; `compare` and
# `reproduce` default to seeds 1-10).
#
# Objective: at Table 3 Test 2's settings (pSize 30, 20 genes of head 6, the default
# terrain) and a budget of 4580 drones (CLONALG's 50 generations at the defaults), the
# mean over the seeds of the relative gap (average - best) / best at the budget at most
# 0.15, with a mean best at the budget no worse than ImmunoOptiDrone's at the same
# budget; among the settings that meet it, the lowest mean best. A setting replaces the
# incumbent default only if its bests are significantly lower, paired by seed (two-sided
# Wilcoxon signed-rank, exact, alpha 0.05); this second rule was added after the first
# sweep, which ranked rho = 2.5 first by 52 points of mean best (docs/model.md, "CLONALG").
#
# Usage: scripts/tune-clonalg.sh [BIN] > table.md   (BIN: the immunooptidrone binary,
# target/release/immunooptidrone by default). Prints the sweep as a Markdown table.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-target/release/immunooptidrone}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# n, beta, rho, d: the defaults, then one parameter at a time, then the pairs tried before.
settings=(
  "10 1 3 3"
  "5 1 3 3" "15 1 3 3" "30 1 3 3"
  "10 0.5 3 3" "10 2 3 3"
  "10 1 1 3" "10 1 2 3" "10 1 2.5 3" "10 1 5 3" "10 1 8 3"
  "10 1 3 0" "10 1 3 1" "10 1 3 6"
  "10 1 5 1" "10 1 2 1" "10 1 5 0"
)

echo "| n, β, ρ, d | CLONALG mean best at 4580 | mean gap | ImmunoOptiDrone mean best | meets the target | against the default: HL of the best's difference, p |"
echo "|---|---|---|---|---|---|"
for s in "${settings[@]}"; do
  read -r n beta rho d <<<"$s"
  cfg="$work/c.toml"
  cp fixtures/table3/test02.toml "$cfg"
  printf '\n[clonalg]\nn = %s\nbeta = %s\nrho = %s\nd = %s\n' "$n" "$beta" "$rho" "$d" >> "$cfg"
  out="$work/out-$n-$beta-$rho-$d"
  "$bin" compare --config "$cfg" --algorithms clonalg,clonal --first-seed 1001 --seeds 10 \
    --max-evaluations 4580 --constraints off --backend cpu --out "$out" >/dev/null 2>&1
  python3 - "$out/runs.csv" "$n, $beta, $rho, $d" "$work/default.csv" <<'PY'
import csv, os, shutil, sys
from itertools import product
rows = list(csv.DictReader(open(sys.argv[1])))
if not os.path.exists(sys.argv[3]):
    shutil.copy(sys.argv[1], sys.argv[3])
base = {r["seed"]: float(r["best_at_budget"]) for r in csv.DictReader(open(sys.argv[3])) if r["algorithm"] == "clonalg"}
mine = {r["seed"]: float(r["best_at_budget"]) for r in rows if r["algorithm"] == "clonalg"}
d = [mine[s] - base[s] for s in sorted(base)]
w = sorted((d[i] + d[j]) / 2 for i in range(len(d)) for j in range(i, len(d)))
hl = w[len(w) // 2] if len(w) % 2 else (w[len(w) // 2 - 1] + w[len(w) // 2]) / 2
nz = [x for x in d if x != 0]
a = sorted(abs(x) for x in nz)
rank = lambda v: (a.index(v) + 1 + len(a) - a[::-1].index(v)) / 2
rk = [rank(abs(x)) for x in nz]
t = sum(r for r, x in zip(rk, nz) if x > 0)
sums = [sum(r for r, g in zip(rk, sg) if g) for sg in product((0, 1), repeat=len(nz))]
p = min(1.0, 2 * min(sum(s >= t for s in sums), sum(s <= t for s in sums)) / len(sums)) if nz else 1.0
def mean(alg, f):
    v = [f(r) for r in rows if r["algorithm"] == alg]
    return sum(v) / len(v)
best = mean("clonalg", lambda r: float(r["best_at_budget"]))
gap = mean("clonalg", lambda r: (float(r["average"]) - float(r["best_at_budget"])) / max(float(r["best_at_budget"]), 1e-9))
clonal = mean("clonal", lambda r: float(r["best_at_budget"]))
ok = "yes" if gap <= 0.15 and best <= clonal else "no"
print(f"| {sys.argv[2]} | {best:.1f} | {gap:.3f} | {clonal:.1f} | {ok} | {hl:.1f}, {p:.3f} |")
PY
done
