"""The flight rate from Python against `immunooptidrone bench`, alternating, median of 5.

Flies random_genomes(100000, 20, 6, seed) on the CPU backend, programs compiled once (as
bench times them: compiled once, then the flight call alone), and reports the parse and
compile time and the conversion in and out separately. Each round runs the binary's
`bench --backend cpu --population 100000 --genes 20 --head 6 --json` and then the Python
flight, so that both see the same load.

    IMMUNOOPTIDRONE_BIN=target/release/immunooptidrone python python/bench/fly_rate.py
"""

import argparse
import json
import os
import statistics
import subprocess
import time

import numpy as np

import immunooptidrone as iod


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--population", type=int, default=100000)
    ap.add_argument("--genes", type=int, default=20)
    ap.add_argument("--head", type=int, default=6)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    binary = os.environ.get("IMMUNOOPTIDRONE_BIN", "target/release/immunooptidrone")
    n, genes, head = args.population, args.genes, args.head

    t = time.perf_counter()
    g = iod.random_genomes(n, genes, head, seed=args.seed)
    draw_s = time.perf_counter() - t
    programs = iod.compile(g["alleles"], head, g["constants"])
    world = iod.World.builtin("sar")  # bench's world: the default scenario
    ev = iod.Evaluator("cpu")
    ev.fly(world, programs)  # the warm-up bench also makes

    bench, flight, call, out = [], [], [], []
    for _ in range(args.rounds):
        p = subprocess.run([binary, "bench", "--backend", "cpu", "--population", str(n),
                            "--genes", str(genes), "--head", str(head), "--seed",
                            str(args.seed), "--json"], capture_output=True, text=True, check=True)
        rows = json.loads(p.stdout)
        rows = rows["results"]
        cpu = next(r for r in rows if r["backend"] == "cpu")
        bench.append(cpu["drone_evals_per_s"])
        t = time.perf_counter()
        ev.fly(world, programs)
        call.append(time.perf_counter() - t)
        lt = ev.last_timings
        flight.append(lt["flight_s"])
        out.append(lt["score_s"] + lt["output_s"])

    med = statistics.median
    py_rate = n / med(flight)
    report = {
        "population": n, "genes": genes, "head": head, "rounds": args.rounds,
        "bench_drones_per_s": med(bench),
        "python_flight_drones_per_s": py_rate,
        "ratio": py_rate / med(bench),
        "python_call_drones_per_s": n / med(call),
        "draw_s": draw_s,
        "parse_s": programs.parse_s,
        "compile_s": programs.compile_s,
        "score_and_output_s": med(out),
        "call_s": med(call),
        "bench_rounds": bench,
        "python_flight_s_rounds": flight,
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
