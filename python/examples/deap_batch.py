"""DEAP's eaSimple evolving drone controllers, each individual a list of allele codes
(immunooptidrone.ALPHABET), with DEAP's toolbox.map replaced by ONE Evaluator.fly call
per generation: the whole offspring flies as a batch (on the GPU with backend="auto").

    python python/examples/deap_batch.py [--generations 15] [--population 100]
"""

import argparse
import random

import numpy as np
from deap import algorithms, base, creator, tools

import immunooptidrone as iod

GENES, HEAD = 6, 5
GENE_LEN = HEAD + 3 * HEAD + 1
FUNCTIONS = (13, 14)  # I, G: heads only
TERMINALS = tuple(range(13))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--generations", type=int, default=15)
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--backend", default="cpu")
    args = ap.parse_args()
    random.seed(args.seed)

    world = iod.World.builtin("sar")
    ev = iod.Evaluator(args.backend)

    creator.create("FitnessMin", base.Fitness, weights=(-1.0,))
    creator.create("Individual", list, fitness=creator.FitnessMin)

    def allele(position):
        in_head = position % GENE_LEN < HEAD
        return random.choice(TERMINALS + FUNCTIONS if in_head else TERMINALS)

    # The initial population is the engine's own random draw (its alphabet's odds).
    start = iter(iod.random_genomes(args.population, GENES, HEAD, seed=args.seed)["alleles"].tolist())

    def individual():
        return creator.Individual(next(start))

    def mutate(ind, rate=0.04):
        for j in range(len(ind)):
            if random.random() < rate:
                ind[j] = allele(j)
        return (ind,)

    toolbox = base.Toolbox()
    toolbox.register("individual", individual)
    toolbox.register("population", tools.initRepeat, list, toolbox.individual)
    toolbox.register("evaluate", lambda ind: None)  # never called one by one: see map
    toolbox.register("mate", tools.cxTwoPoint)  # positions keep their head or tail
    toolbox.register("mutate", mutate)
    toolbox.register("select", tools.selTournament, tournsize=3)

    def batch_map(func, individuals):
        individuals = list(individuals)
        if func is not toolbox.evaluate:
            return list(map(func, individuals))
        if not individuals:
            return []
        flights = ev.fly(world, np.array(individuals, dtype=np.uint8), head=HEAD)
        return [(f,) for f in flights["fitness"].tolist()]

    toolbox.register("map", batch_map)

    stats = tools.Statistics(lambda ind: ind.fitness.values[0])
    stats.register("best", np.min)
    stats.register("average", np.mean)
    hall = tools.HallOfFame(1)
    pop = toolbox.population(n=args.population)
    _, log = algorithms.eaSimple(pop, toolbox, cxpb=0.7, mutpb=0.3, ngen=args.generations,
                                 stats=stats, halloffame=hall, verbose=False)
    print(f"DEAP eaSimple on {world.landscape} ({ev.backend}), {args.population} drones, "
          f"one fly call per generation")
    print(f"{'gen':>4} {'evals':>6} {'best':>10} {'average':>10}")
    for row in log:
        print(f"{row['gen']:>4} {row['nevals']:>6} {row['best']:>10.2f} {row['average']:>10.2f}")
    best = hall[0]
    text = iod.kexpr(np.array([best], dtype=np.uint8), HEAD)[0]
    print(f"best fitness {best.fitness.values[0]:.2f}: {text}")


if __name__ == "__main__":
    main()
