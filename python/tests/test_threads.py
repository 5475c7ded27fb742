"""Runs that never get stuck: an Evaluator, a Run and an Optimizer shared between threads
never deadlock (a reader never waits on a flying thread while holding the GIL), and
Ctrl-C stops a long fly between its chunks. Each scenario runs in a subprocess with a
timeout, so that a hang fails the test instead of blocking the suite."""

import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import immunooptidrone as iod

from conftest import SMALL

TIMEOUT = 120


def run_script(code, timeout=TIMEOUT, **kwargs):
    """Runs `code` in a fresh interpreter; fails (rather than hangs) past `timeout`."""
    try:
        p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                           text=True, timeout=timeout, **kwargs)
    except subprocess.TimeoutExpired:
        pytest.fail(f"the script hung for {timeout} s (a deadlock)")
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_four_threads_share_one_evaluator():
    out = run_script("""
        import threading
        import numpy as np
        import immunooptidrone as iod

        ev = iod.Evaluator("cpu")
        world = iod.World.builtin("sar")
        g = iod.random_genomes(300, 4, 4, seed=3, strings=True)
        want = ev.fly(world, g["alleles"], head=4, constants=g["constants"])
        wrong = []

        def work(k):
            for i in range(8):
                if (i + k) % 2:
                    got = ev.fly(world, g["kexpr"], head=4)
                else:
                    got = ev.fly(world, g["alleles"], head=4, constants=g["constants"])
                for key in want:
                    if not np.array_equal(got[key], want[key]):
                        wrong.append((k, i, key))

        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        print("wrong", len(wrong))
    """)
    assert out.split() == ["wrong", "0"]


def test_reading_an_evaluator_while_another_thread_flies():
    out = run_script("""
        import threading
        import immunooptidrone as iod

        ev = iod.Evaluator("cpu")
        world = iod.World.builtin("sar")
        g = iod.random_genomes(2000, 4, 4, seed=3)
        p = iod.compile(g["alleles"], 4, g["constants"])
        done = threading.Event()

        def fly():
            for _ in range(10):
                ev.fly(world, p)
            done.set()

        t = threading.Thread(target=fly)
        t.start()
        reads = 0
        while not done.is_set():
            ev.last_timings, repr(ev), ev.backend, ev.adapter
            reads += 1
        t.join()
        print("flight_s" in ev.last_timings, reads > 0)
    """)
    assert out.split() == ["True", "True"]


def test_reading_a_run_while_another_thread_iterates_it(tmp_path):
    cfg = tmp_path / "gep.toml"
    cfg.write_text(SMALL.format(algorithm="gep").replace("generations = 6", "generations = 30"))
    out = run_script(f"""
        import threading
        import immunooptidrone as iod

        run = iod.Run(config={str(cfg)!r}, backend="cpu", plots=False)
        records = []
        t = threading.Thread(target=lambda: records.extend(run))
        t.start()
        reads = 0
        while t.is_alive():
            run.outcome, run.generation, run.notes, run.config_toml, run.summary_json
            if run.generation is not None:
                run.population()
            reads += 1
        t.join()
        print(run.outcome, run.generation, len(records), reads > 0)
    """)
    assert out.split() == ["finished", "30", "31", "True"]


def test_reading_an_optimizer_while_another_thread_asks_and_tells(tmp_path):
    cfg = tmp_path / "clonal.toml"
    cfg.write_text(SMALL.format(algorithm="clonal").replace("generations = 6", "generations = 40"))
    out = run_script(f"""
        import threading
        import numpy as np
        import immunooptidrone as iod

        opt = iod.Optimizer(config={str(cfg)!r})

        def drive():
            while (a := opt.ask()) is not None:
                opt.tell(np.arange(len(a["kexpr"]), dtype=np.float64))

        t = threading.Thread(target=drive)
        t.start()
        while t.is_alive():
            opt.phase, opt.generation, opt.best, opt.done, opt.head, opt.genes, opt.algorithm
            if opt.generation is not None:
                opt.population()
        t.join()
        print(opt.done, opt.generation)
    """)
    assert out.split() == ["True", "40"]


def test_ctrl_c_stops_a_long_fly():
    # A world where drones live long (100 000 cycles), and a population whose flight
    # takes about two minutes on this machine, timed on a sample first.
    code = textwrap.dedent("""
        import signal, sys, time
        # Ctrl-C as at a terminal: a process started in the background by a
        # non-interactive shell (as CI may run the tests) inherits SIGINT ignored, and
        # Python then installs no KeyboardInterrupt handler of its own.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        import immunooptidrone as iod

        ev = iod.Evaluator("cpu")
        world = iod.World(lifespan=100000, power=1e6)
        g = iod.random_genomes(100, 4, 4, seed=1)
        t = time.perf_counter()
        ev.fly(world, g["alleles"], head=4, constants=g["constants"])
        per_drone = (time.perf_counter() - t) / 100
        n = max(1000, int(120 / per_drone))
        g = iod.random_genomes(n, 4, 4, seed=1)
        p = iod.compile(g["alleles"], 4, g["constants"])
        print("flying", n, flush=True)
        t = time.perf_counter()
        try:
            ev.fly(world, p)
        except KeyboardInterrupt:
            print("interrupted", time.perf_counter() - t, flush=True)
            sys.exit(3)
        print("flew", time.perf_counter() - t, flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()
        assert line.startswith("flying"), line + p.stderr.read()
        time.sleep(1.0)
        p.send_signal(signal.SIGINT)
        try:
            out, err = p.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            pytest.fail("Ctrl-C did not stop the fly within 30 s")
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 3, out + err
    assert out.startswith("interrupted")


def test_a_chunked_fly_equals_drones_flown_one_by_one():
    ev = iod.Evaluator("cpu")
    world = iod.World.builtin("sar")
    g = iod.random_genomes(700, 3, 4, seed=11)
    whole = ev.fly(world, g["alleles"], head=4, constants=g["constants"])
    for start in range(0, 700, 97):
        part = ev.fly(world, g["alleles"][start:start + 97], head=4,
                      constants=g["constants"][start:start + 97])
        for key in whole:
            np.testing.assert_array_equal(part[key], whole[key][start:start + 97], err_msg=key)
