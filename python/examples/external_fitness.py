"""Ask/tell with a fitness the engine does not know: the drones fly in the config's world
(Evaluator.fly), and NumPy scores where they ended against TWO victims, the scenario's
target and a second one, each drone rewarded for the nearer, plus the damage it took.

    python python/examples/external_fitness.py [--generations 10] [--algorithm clonal]
"""

import argparse

import numpy as np

import immunooptidrone as iod

SECOND_VICTIM = np.array([700.0, 300.0])  # metres, on the ground


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--generations", type=int, default=10)
    ap.add_argument("--algorithm", default="clonal", choices=["gep", "clonal", "clonalg"])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--backend", default="cpu")
    args = ap.parse_args()

    config = {"generations": args.generations, "pSize": 40, "nGenes": 6, "hLength": 5,
              "clonal": {"portion": 4}, "clonalg": {"n": 10, "d": 3}}
    opt = iod.Optimizer(algorithm=args.algorithm, config=config, seed=args.seed)
    ev = iod.Evaluator(args.backend)
    world = opt.world
    first_victim = np.array(world.target)
    print(f"{opt.algorithm} on {world.landscape}: victims at {first_victim.tolist()} "
          f"and {SECOND_VICTIM.tolist()} m")
    asks = 0
    while (asked := opt.ask()) is not None:
        asks += 1
        flights = ev.fly(world, asked["alleles"], head=opt.head, constants=asked["constants"])
        xy = flights["position"][:, :2]
        nearer = np.minimum(np.linalg.norm(xy - first_victim, axis=1),
                            np.linalg.norm(xy - SECOND_VICTIM, axis=1))
        fitness = 10.0 * nearer + 2.0 * flights["health"]
        before = opt.generation
        opt.tell(fitness)
        if opt.generation != before:
            pop = opt.population()
            print(f"gen {opt.generation:>3}  best {pop['fitness'].min():9.2f}  "
                  f"average {pop['fitness'].mean():9.2f}")
    print(f"{asks} asks; best {opt.best['fitness']:.2f}: {opt.best['kexpr']}")


if __name__ == "__main__":
    main()
