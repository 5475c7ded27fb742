"""Run equals `immunooptidrone run`: history.csv byte for byte, a single population and
islands; an interrupted Run with out resumes identically."""

import numpy as np
import pytest

import immunooptidrone as iod

ISLANDS = "\n[islands]\ncount = 3\nmigration_interval = 2\nmigrants = 1\n"


def cli_run(cli, cfg, out, *flags):
    cli("run", "--config", cfg, "--out", out, "--backend", "cpu", "--quiet", "--no-plots", *flags)
    return out


@pytest.mark.parametrize("algorithm,extra", [("gep", ""), ("clonal", ""), ("clonalg", ""), ("gep", ISLANDS)])
def test_history_equals_the_cli(algorithm, extra, small_config, cli, tmp_path):
    cfg = small_config(algorithm, extra)
    want = cli_run(cli, cfg, tmp_path / "cli", "--seed", 5)
    run = iod.Run(config=str(cfg), seed=5, backend="cpu", out=str(tmp_path / "py"), plots=False)
    records = list(run)
    assert [r["generation"] for r in records] == list(range(7))
    assert run.outcome == "finished"
    for name in ["history.csv", "best.kexpr", "top.kexpr", "config.toml"]:
        assert (tmp_path / "py" / name).read_bytes() == (want / name).read_bytes(), name
    assert (tmp_path / "py" / "checkpoint.zst").is_file()
    assert (tmp_path / "py" / "summary.json").is_file()
    last = records[-1]
    assert set(last) >= {"best", "average", "worst", "evaluations", "evaluation_s", "host_s"}
    assert last["distinct_flights"] >= 1 and last["mean_hamming"] >= 0.0
    pop = run.population()
    assert pop["fitness"].min() == last["best"] if not extra else True
    assert pop["alleles"].dtype == np.uint8 and len(pop["kexpr"]) == len(pop["fitness"])


def test_a_dict_config_runs_as_its_file(small_config, tmp_path):
    import tomllib

    cfg = small_config()
    a = [r["best"] for r in iod.Run(config=str(cfg), backend="cpu")]
    b = [r["best"] for r in iod.Run(config=tomllib.loads(cfg.read_text()), backend="cpu")]
    assert a == b


def test_an_interrupted_run_resumes_identically(small_config, cli, tmp_path):
    cfg = small_config("clonal")
    want = cli_run(cli, cfg, tmp_path / "cli")
    out = tmp_path / "py"
    run = iod.Run(config=str(cfg), backend="cpu", out=str(out), plots=False)
    for r in run:
        if r["generation"] == 2:
            run.stop()
    assert run.outcome == "interrupted"
    assert run.generation < 6
    again = iod.Run.resume(str(out), backend="cpu", plots=False)
    assert again.wait() == "finished"
    assert (out / "history.csv").read_bytes() == (want / "history.csv").read_bytes()
    assert (out / "best.kexpr").read_bytes() == (want / "best.kexpr").read_bytes()


def test_a_resumed_run_with_more_generations_equals_the_cli(small_config, cli, tmp_path):
    cfg = small_config()
    a = cli_run(cli, cfg, tmp_path / "cli")
    cli("run", "--resume", a, "--generations", 9, "--backend", "cpu", "--quiet", "--no-plots")
    b = tmp_path / "py"
    iod.Run(config=str(cfg), backend="cpu", out=str(b), plots=False).wait()
    records = list(iod.Run.resume(str(b), generations=9, backend="cpu", plots=False))
    assert [r["generation"] for r in records] == [7, 8, 9]
    assert (b / "history.csv").read_bytes() == (a / "history.csv").read_bytes()


def test_a_dropped_run_stops(small_config):
    run = iod.Run(config=str(small_config()), backend="cpu", generations=1000)
    next(run)
    del run  # the thread stops at its next generation; nothing hangs


def test_a_run_over_scenario_sets_reports_its_test_columns(tmp_path):
    from conftest import FIXTURES

    cfg = str(FIXTURES / "scenarios" / "sar32.toml")
    run = iod.Run(config=cfg, backend="cpu", out=str(tmp_path / "py"), generations=2, plots=False)
    records = list(run)
    lines = (tmp_path / "py" / "history.csv").read_text().splitlines()
    assert lines[0].endswith(",test_fitness,test_success")
    for r, line in zip(records, lines[1:]):
        cells = line.split(",")
        assert r["test_fitness"] == float(cells[-2]) and r["test_success"] == float(cells[-1])
    # Ask/tell takes one evaluation a chromosome: the sets would not be flown, so refused.
    with pytest.raises(Exception, match="sets would not be flown"):
        iod.Optimizer(config=cfg)
