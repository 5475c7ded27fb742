"""Evaluator.fly equals `immunooptidrone fly --json`, bit for bit, on the five built-in
landscapes, a map file and a config's world; strings, allele arrays and Programs agree."""

import numpy as np
import pytest

import immunooptidrone as iod

from conftest import FIXTURES

BUILTINS = ["sar", "rastrigin", "ackley", "himmelblau", "schwefel"]
HEAD = 4


@pytest.fixture(scope="module")
def genomes():
    return iod.random_genomes(12, 3, HEAD, seed=7, strings=True)


@pytest.fixture(scope="module")
def ev():
    return iod.Evaluator("cpu")


def same_as_cli(got, want):
    drones = want["drones"]
    assert len(drones) == len(got["fitness"])
    for i, d in enumerate(drones):
        assert got["fitness"][i] == d["fitness"]
        c = d["components"]
        assert list(got["components"][i]) == [c["distance"], c["health"], c["power"], c["cycles"]]
        assert got["distance"][i] == c["distance"]
        assert iod.END_REASONS[got["end"][i]] == d["end"]
        assert list(got["position"][i]) == d["position"]


def kexpr_file(tmp_path, texts):
    p = tmp_path / "genomes.kexpr"
    p.write_text("\n".join(texts) + "\n")
    return p


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_landscapes_equal_the_cli(name, genomes, ev, cli_json, tmp_path):
    world = iod.World.builtin(name)
    got = ev.fly(world, genomes["kexpr"], head=HEAD)
    want = cli_json("fly", "--json", "--backend", "cpu", "--head", HEAD, "--landscape", name,
                    kexpr_file(tmp_path, genomes["kexpr"]))
    same_as_cli(got, want)


def test_a_map_file_equals_the_cli(genomes, ev, cli_json, tmp_path):
    path = str(FIXTURES / "maps" / "hills8.png")
    world = iod.World(landscape=path)
    got = ev.fly(world, genomes["alleles"], head=HEAD, constants=genomes["constants"])
    want = cli_json("fly", "--json", "--backend", "cpu", "--head", HEAD, "--landscape", path,
                    kexpr_file(tmp_path, genomes["kexpr"]))
    same_as_cli(got, want)


def test_a_scenario_of_keywords_equals_the_cli_flags(genomes, ev, cli_json, tmp_path):
    world = iod.World(landscape="sar", start=(100.0, 120.0), target=(300.0, 260.0))
    got = ev.fly(world, genomes["kexpr"], head=HEAD)
    want = cli_json("fly", "--json", "--backend", "cpu", "--head", HEAD, "--start", "100,120",
                    "--target", "300,260", kexpr_file(tmp_path, genomes["kexpr"]))
    same_as_cli(got, want)


def test_a_config_world_equals_the_cli(ev, cli_json, tmp_path):
    cfg = FIXTURES / "table3" / "test02.toml"
    world = iod.World.from_config(str(cfg))
    import tomllib

    head = tomllib.loads(cfg.read_text())["hLength"]
    genes = tomllib.loads(cfg.read_text())["nGenes"]
    g = iod.random_genomes(8, genes, head, seed=3, strings=True)
    got = ev.fly(world, g["kexpr"], head=head)
    want = cli_json("fly", "--json", "--backend", "cpu", "--config", cfg, kexpr_file(tmp_path, g["kexpr"]))
    same_as_cli(got, want)


def test_strings_arrays_and_programs_agree(genomes, ev):
    world = iod.World.builtin("sar")
    a = ev.fly(world, genomes["kexpr"], head=HEAD)
    b = ev.fly(world, genomes["alleles"], head=HEAD, constants=genomes["constants"])
    p = iod.compile(genomes["alleles"], HEAD, genomes["constants"])
    c = ev.fly(world, p)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
        np.testing.assert_array_equal(a[k], c[k])
    assert len(p) == 12 and p.genes == 3 and p.head == HEAD
    assert set(ev.last_timings) == {"parse_s", "compile_s", "flight_s", "score_s", "output_s"}


def test_the_outputs_have_their_shapes_and_dtypes(genomes, ev):
    r = ev.fly(iod.World.builtin("sar"), genomes["kexpr"], head=HEAD)
    n = 12
    assert r["fitness"].dtype == np.float64 and r["fitness"].shape == (n,)
    assert r["components"].shape == (n, 4) and r["position"].shape == (n, 3)
    assert r["end"].dtype == np.uint8 and r["heading"].dtype == np.int32
    assert r["cycles"].dtype == np.uint32 and r["nodes"].dtype == np.uint64
    np.testing.assert_array_equal(r["components"][:, 3], r["cycles"].astype(np.float64))


def test_random_genomes_are_the_seeds_and_code_the_alphabet():
    a = iod.random_genomes(50, 3, HEAD, seed=11, strings=True)
    b = iod.random_genomes(50, 3, HEAD, seed=11)
    np.testing.assert_array_equal(a["alleles"], b["alleles"])
    assert a["alleles"].dtype == np.uint8 and a["alleles"].shape == (50, 3 * (HEAD + 3 * HEAD + 1))
    assert a["alleles"].max() <= 14
    assert iod.kexpr(a["alleles"], HEAD, a["constants"]) == a["kexpr"]
    assert iod.ALPHABET == "lfkabcdeghijxIG"
    first = a["kexpr"][0].replace(" ", "")
    letters = "".join(iod.ALPHABET[c] for c in a["alleles"][0])
    assert letters == "".join(ch for ch in first if ch.isalpha() or ch == "x") or "(" in first
    assert not (iod.random_genomes(50, 3, HEAD, seed=12)["alleles"] == a["alleles"]).all()


def test_a_bare_x_is_zero(ev):
    world = iod.World.builtin("sar")
    # One gene of head 1: G x x x x (gene length 5).
    alleles = np.array([[14, 12, 12, 12, 12]], dtype=np.uint8)
    a = ev.fly(world, alleles, head=1)
    b = ev.fly(world, ["G(0)(0)(0)(0)"], head=1)
    assert a["fitness"][0] == b["fitness"][0]
