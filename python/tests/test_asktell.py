"""Ask/tell with the fitness of Evaluator.fly on the config's world gives the populations
of Run with the same config and seed, generation by generation."""

import numpy as np
import pytest

import immunooptidrone as iod


def run_populations(cfg, seed):
    run = iod.Run(config=str(cfg), seed=seed, backend="cpu")
    return [run.population() for _ in run]


@pytest.mark.parametrize("algorithm,phases", [("gep", 1), ("clonal", 2), ("clonalg", 2)])
def test_ask_tell_equals_run(algorithm, phases, small_config):
    cfg = small_config(algorithm)
    want = run_populations(cfg, 9)
    ev = iod.Evaluator("cpu")
    opt = iod.Optimizer(config=str(cfg), seed=9)
    assert opt.algorithm == algorithm
    got, asks, phases_seen = [], 0, []
    assert opt.phase is None
    while (asked := opt.ask()) is not None:
        asks += 1
        phases_seen.append(opt.phase)
        r = ev.fly(opt.world, asked["alleles"], head=opt.head, constants=asked["constants"])
        assert ev.fly(opt.world, asked["kexpr"], head=opt.head)["fitness"].tolist() == r["fitness"].tolist()
        before = opt.generation
        opt.tell(r["fitness"], r["components"])
        if opt.generation != before:
            got.append(opt.population())
    assert opt.done and opt.phase is None
    assert asks == 1 + phases * 6
    assert phases_seen == [(0, 0)] + [(g, k) for g in range(1, 7) for k in range(phases)]
    assert len(got) == len(want) == 7
    for g, w in zip(got, want):
        assert g["kexpr"] == w["kexpr"]
        np.testing.assert_array_equal(g["fitness"], w["fitness"])
        np.testing.assert_array_equal(g["alleles"], w["alleles"])
    assert opt.best["fitness"] == min(p["fitness"].min() for p in want)


def test_the_algorithm_argument_overrides_the_config(small_config):
    opt = iod.Optimizer(algorithm="clonal", config=str(small_config("gep")))
    assert opt.algorithm == "clonal"
    assert opt.generation is None and opt.best is None
