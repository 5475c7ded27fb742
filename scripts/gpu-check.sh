#!/usr/bin/env bash
# gpu-check.sh [--backend gpu|software] [--quick]
#
# Builds the release binary, then on one wgpu backend: lists the adapters, verifies the
# shader against the CPU reference (10^6 drones), benches it beside the CPU reference at
# 10^4, 10^5 and 10^6 drones, sweeps the cycles per dispatch (the slices of a flight) at
# 10^5 drones, and runs a 10^6-drone experiment for 2 generations. Prints ONE JSON line on
# stdout:
#
#   {"backend": B, "adapter": "...", "verify": {"compared": N, "mismatches": M},
#    "bench": [bench rows ...], "host": [{"algorithm", "us_per_drone",
#             "us_per_population_drone", "floor_us_per_drone", "floor_ratio", ...} ...],
#    "slices": [bench rows of the sweep, one per cycles per dispatch, the cpu row first],
#    "run": {"elapsed_s": S, "timings": {...} or null}}
#
# Everything else (the build, the adapter list, progress) goes to stderr. Sized to finish
# within 5 minutes on one H100 with 16 cores, the build included. `--quick` runs the same
# steps at small sizes (verify 2·10^4, bench 10^3 and 10^4, sweep 10^4, run 10^4 × 2),
# which a software adapter (lavapipe) on two cores finishes in a few minutes.
#
# Exits non-zero if a step fails or any drone differs from the CPU reference; the JSON
# line is still printed when the steps ran. The line is assembled with python3 where
# present, else with plain bash (set IMMUNOOPTIDRONE_GPU_CHECK_JSON=bash to force that).
set -euo pipefail

backend=gpu
quick=0
while [[ $# -gt 0 ]]; do
    case "$1" in
        --backend)
            [[ $# -ge 2 ]] || { echo "error: --backend needs gpu or software" >&2; exit 2; }
            backend="$2"
            shift 2
            ;;
        --backend=*)
            backend="${1#--backend=}"
            shift
            ;;
        --quick)
            quick=1
            shift
            ;;
        -h | --help)
            sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'
            exit 0
            ;;
        *)
            echo "error: unknown argument $1 (usage: $0 [--backend gpu|software] [--quick])" >&2
            exit 2
            ;;
    esac
done
case "$backend" in
    gpu | software) ;;
    *)
        echo "error: --backend must be gpu or software, not $backend" >&2
        exit 2
        ;;
esac

if [[ $quick -eq 1 ]]; then
    verify_n=20000
    bench_sizes=(1000 10000)
    run_n=10000
else
    verify_n=1000000
    bench_sizes=(10000 100000 1000000)
    run_n=1000000
fi

cd "$(dirname "${BASH_SOURCE[0]}")/.."
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
# Lavapipe and the EGL loader want a runtime directory.
if [[ -z "${XDG_RUNTIME_DIR:-}" ]]; then
    export XDG_RUNTIME_DIR="$tmp/xdg"
    mkdir -m 700 "$XDG_RUNTIME_DIR"
fi

started=$SECONDS
step() { echo "gpu-check [$((SECONDS - started)) s]: $*" >&2; }

step "cargo build --release"
cargo build --release --quiet >&2
bin=target/release/immunooptidrone

step "adapters"
"$bin" adapters >&2

failed=0
step "verify --backend $backend --population $verify_n"
if ! "$bin" verify --backend "$backend" --population "$verify_n" --json >"$tmp/verify.json"; then
    failed=1
fi
[[ -s "$tmp/verify.json" ]] || { echo "error: verify printed no report" >&2; exit 1; }

bench_files=()
for n in "${bench_sizes[@]}"; do
    # The 10^6-drone row has one timed repeat (its CPU reference alone takes seconds).
    repeats=3
    [[ $n -ge 1000000 ]] && repeats=1
    # Host microseconds per drone (two generations of GEP and of clonal selection on the
    # CPU) are measured at the second size only: 10^5 (10^4 with --quick).
    host=(--no-host)
    [[ $n -eq ${bench_sizes[1]} ]] && host=()
    step "bench --backend $backend --population $n --repeats $repeats ${host[*]}"
    if ! "$bin" bench --backend "$backend" --population "$n" --repeats "$repeats" --json \
        "${host[@]}" >"$tmp/bench-$n.json"; then
        failed=1
    fi
    [[ -s "$tmp/bench-$n.json" ]] || { echo "error: bench printed no report" >&2; exit 1; }
    bench_files+=("$tmp/bench-$n.json")
done

# The slice sweep: one timed repeat per cycles per dispatch (4294967295: a whole flight in
# one dispatch, or the most the adapter allows), at the middle size.
slice_counts=4,8,16,32,64,4294967295
step "bench --backend $backend --population ${bench_sizes[1]} --cycles-per-dispatch $slice_counts"
if ! "$bin" bench --backend "$backend" --population "${bench_sizes[1]}" --repeats 1 --no-host \
    --cycles-per-dispatch "$slice_counts" --json >"$tmp/slices.json"; then
    failed=1
fi
[[ -s "$tmp/slices.json" ]] || { echo "error: bench printed no report" >&2; exit 1; }

step "run --population $run_n --generations 2 --backend $backend"
"$bin" run --population "$run_n" --generations 2 --backend "$backend" --no-plots --json \
    --quiet --out "$tmp/run" >"$tmp/run.json"
summary="$tmp/run/summary.json"
step "done"

# Assembles the line with python3.
assemble_python() {
    python3 - "$backend" "$tmp/verify.json" "$summary" "$tmp/slices.json" "${bench_files[@]}" <<'EOF'
import json, sys
backend, verify_path, summary_path, slices_path, *bench_paths = sys.argv[1:]
verify = json.load(open(verify_path))
summary = json.load(open(summary_path))
reports = [json.load(open(p)) for p in bench_paths]
rows = [row for r in reports for row in r["results"]]
host = [h for r in reports for h in r.get("host", [])]
line = {
    "backend": backend,
    "adapter": verify["adapter"],
    "verify": {"compared": verify["compared"], "mismatches": verify["mismatches"]},
    "bench": rows,
    "host": host,
    "slices": json.load(open(slices_path))["results"],
    "run": {"elapsed_s": summary.get("elapsed_s"), "timings": summary.get("timings")},
}
print(json.dumps(line, separators=(",", ":")))
EOF
}

# The value of the top-level key $1 (one line, two-space indent) of the pretty-printed
# JSON file $2, without its trailing comma.
top_value() {
    sed -n "s/^  \"$1\": \(.*\)$/\1/p" "$2" | head -n 1 | sed 's/,$//'
}

# The top-level value $1 of the pretty-printed JSON file $2 on one line: a one-line value
# as it stands, an array or object from its opening line to its closing one (two-space
# indent) with each line's indentation dropped; nothing where the key is absent.
top_json() {
    local v
    v="$(top_value "$1" "$2")"
    if [[ "$v" == "[" || "$v" == "{" ]]; then
        sed -n "/^  \"$1\": [[{]\$/,/^  []}],\{0,1\}\$/p" "$2" |
            sed '1s/^  "[^"]*": //; s/^ *//; $s/,$//' | tr -d '\n'
    else
        printf '%s' "$v"
    fi
}

# Assembles the line with bash and sed alone, from serde_json's pretty-printed layout.
assemble_bash() {
    local adapter compared mismatches rows="" host="" slices elapsed timings block
    adapter="$(top_value adapter "$tmp/verify.json")"
    compared="$(top_value compared "$tmp/verify.json")"
    mismatches="$(top_value mismatches "$tmp/verify.json")"
    for f in "${bench_files[@]}"; do
        block="$(top_json results "$f")"
        block="${block#\[}"
        block="${block%\]}"
        [[ -n "$block" ]] || continue
        rows="${rows:+$rows,}$block"
        block="$(top_json host "$f")"
        block="${block#\[}"
        block="${block%\]}"
        [[ -n "${block//[[:space:]]/}" ]] && host="${host:+$host,}$block"
    done
    slices="$(top_json results "$tmp/slices.json")"
    elapsed="$(top_value elapsed_s "$summary")"
    timings="$(top_json timings "$summary")"
    printf '{"backend":"%s","adapter":%s,"verify":{"compared":%s,"mismatches":%s},"bench":[%s],"host":[%s],"slices":%s,"run":{"elapsed_s":%s,"timings":%s}}\n' \
        "$backend" "${adapter:-null}" "${compared:-null}" "${mismatches:-null}" "$rows" \
        "$host" "${slices:-null}" "${elapsed:-null}" "${timings:-null}"
}

if [[ "${IMMUNOOPTIDRONE_GPU_CHECK_JSON:-}" != bash ]] && command -v python3 >/dev/null 2>&1; then
    assemble_python
else
    assemble_bash
fi
exit "$failed"
