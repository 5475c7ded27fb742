#!/usr/bin/env bash
# Checks that the builds CI makes resolve every shared crate with the same features, so
# that each is compiled once (docs/ci.md, "One build per feature set"): the binary
# (`cargo build --release`), the tests (`cargo test --release`, dev-dependencies in), the
# Python package (`-p immunooptidrone-python`, as maturin builds it) and the MPI tests
# (`--features mpi`). Cargo resolves features per build, so a dev-dependency or the Python
# crate's dependencies can turn on a feature of a crate the engine uses, and every crate
# above it is then compiled again. The feature pins in Cargo.toml keep them equal; this
# script fails, naming the crates, when they drift apart (after a dependency update, say).
#
# The MPI build adds host-side crates for bindgen (regex, for one, built for the host with
# other features than the engine's): its extra instances are allowed, as long as every
# instance the other builds have is among its own.
set -euo pipefail
cd "$(dirname "$0")/.."

tree() {
  cargo tree --locked --prefix none -f '{p} [{f}]' "$@" \
    | sed 's/ (\*)//; s/ (proc-macro)//' | grep -v '^immunooptidrone' | sort -u
}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
tree -e no-dev > "$dir/build"
tree > "$dir/test"
tree -p immunooptidrone-python -e no-dev > "$dir/python"
tree --features mpi > "$dir/mpi"

python3 - "$dir" <<'PY'
import re, sys
from collections import defaultdict

def read(name):
    out = defaultdict(set)
    for line in open(f"{sys.argv[1]}/{name}"):
        m = re.match(r"(\S+ v\S+)(?: \(.*?\))? \[(.*)\]$", line.strip())
        if m:
            out[m.group(1)].add(m.group(2))
    return out

builds = {name: read(name) for name in ["build", "test", "python", "mpi"]}
bad = []
for pkg in sorted(set().union(*builds.values())):
    have = {name: b[pkg] for name, b in builds.items() if pkg in b}
    strict = [have[n] for n in ["build", "test", "python"] if n in have]
    if any(s != strict[0] for s in strict):
        bad.append(f"{pkg}: " + "; ".join(f"{n} [{' | '.join(sorted(s))}]" for n, s in have.items()))
    elif strict and "mpi" in have and not strict[0] <= have["mpi"]:
        bad.append(f"{pkg}: mpi [{' | '.join(sorted(have['mpi']))}] lacks [{' | '.join(sorted(strict[0]))}]")
if bad:
    print("crates resolved with different features in different builds (each is compiled once per set):")
    for b in bad:
        print("  " + b)
    print("pin the union of their features in Cargo.toml (see the comment on the feature pins)")
    sys.exit(1)
print(f"features agree across the binary, test, Python and MPI builds ({len(builds['test'])} crates)")
PY
