"""Threads, Ctrl+C, recordings."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

import pfclab


def _long_scenario():
    """scenario1-long at tight tolerances and n = 200: a run of several seconds."""
    s = pfclab.Scenario.load("scenario1-long")
    s.update({"plant": {"n": 200}, "sim": {"rtol": 1e-8, "atol": 1e-9}})
    return s


def test_a_run_releases_the_gil():
    """While one thread is inside pfclab.run, another runs Python code."""
    s = pfclab.Scenario.load("scenario1-long")
    s.update({"plant": {"n": 1000}, "sim": {"rtol": 1e-9, "atol": 1e-10}})
    done = threading.Event()
    ticks = []

    def other():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=other)
    t.start()
    start = time.perf_counter()
    pfclab.run(s)
    end = time.perf_counter()
    done.set()
    t.join()
    inside = [x for x in ticks if start < x < end]
    # the other thread ran all along: no gap longer than 0.2 s while pfclab worked
    gaps = [b - a for a, b in zip([start] + inside, inside + [end])]
    assert len(inside) > 10 and max(gaps) < 0.2, (len(inside), max(gaps))


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="reads the threads from /proc (Linux)")
def test_two_threads_compute_at_once():
    """Two Python threads calling pfclab.run: both computations are under way at the same
    moment, each on a thread of its own (which the system runs on two cores), as a third
    thread sees in /proc. With the GIL held there would never be two."""
    s = pfclab.Scenario.load("scenario1-long")
    s.update({"plant": {"n": 1000}, "sim": {"rtol": 1e-9, "atol": 1e-10}})
    results, seen, done = [], [], threading.Event()

    def workers():
        n = 0
        for t in os.listdir("/proc/self/task"):
            try:
                with open(f"/proc/self/task/{t}/comm") as f:
                    n += f.read().startswith("pfclab simulat")
            except OSError:
                pass
        return n

    def watch():
        while not done.is_set():
            seen.append(workers())
            time.sleep(0.005)

    w = threading.Thread(target=watch)
    w.start()
    threads = [threading.Thread(target=lambda: results.append(pfclab.run(s))) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    done.set()
    w.join()
    assert len(results) == 2 and results[0][0].k_final == results[1][0].k_final
    assert max(seen) == 2, f"at most {max(seen)} computation(s) at once"


CHILD = textwrap.dedent(
    """
    import sys, time, pfclab
    s = pfclab.Scenario.load("scenario1-long")
    s.update({"plant": {"n": 2000}, "sim": {"rtol": 1e-10, "atol": 1e-11}})
    print("started", flush=True)
    t0 = time.perf_counter()
    try:
        pfclab.{call}
    except KeyboardInterrupt:
        print(f"interrupted {time.perf_counter() - t0:.3f}", flush=True)
        sys.exit(3)
    print("finished", flush=True)
    """
)


# (an analysis is short, at most ≈ 1 s at the largest grid: the long calls are runs and atlases)
@pytest.mark.parametrize("call", ["run(s)", "atlas(s, grid={'J2': (0.5, 1.5, 8)}, jobs=2)"])
def test_ctrl_c_interrupts_a_long_call(call):
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD.replace("{call}", call)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)
    assert p.poll() is None, "the call finished before the signal: make it longer"
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    took = time.perf_counter() - sent
    assert p.returncode == 3, (out, err)
    assert "interrupted" in out
    assert took < 1.0, f"{took:.2f} s from SIGINT to the exception"


@pytest.mark.skipif(not pfclab.has_rerun(), reason="a build without the rerun feature")
def test_a_recording_is_the_commands(cli, tmp_path):
    """record() writes what --save writes: the command's verifier reads the same layout."""
    r = pfclab.run("scenario1-tracking", t_end=10.0)
    mine, theirs = tmp_path / "mine.rrd", tmp_path / "theirs.rrd"
    pfclab.record(r, mine)
    cli.run("run", "scenario1-tracking", "--t-end", "10", "--save", str(theirs))
    a = cli.run("record", "--verify", str(mine)).stdout
    b = cli.run("record", "--verify", str(theirs)).stdout

    def layout(text):  # the verdict line without the path and the size
        return text.split(":", 1)[1].rsplit(",", 1)[0]

    assert a.startswith(f"{mine}: ok") and layout(a) == layout(b)
    an = pfclab.analyze("paper", n=40)
    an.record(tmp_path / "analysis.rrd", open_at_end=True)
    v = cli.run("record", "--verify", str(tmp_path / "analysis.rrd")).stdout
    assert ": ok" in v and "blueprint" in v
    # a folder that does not exist: an OSError naming it, and no file left behind
    with pytest.raises(OSError, match="no-such-folder"):
        pfclab.record(r, tmp_path / "no-such-folder" / "x.rrd")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["analysis.rrd", "mine.rrd", "theirs.rrd"]


@pytest.mark.skipif(pfclab.has_rerun(), reason="a build with the rerun feature")
def test_a_build_without_rerun_says_so(tmp_path):
    r = pfclab.run("paper", t_end=1.0)
    with pytest.raises(pfclab.PfclabError, match="no Rerun support"):
        pfclab.record(r, tmp_path / "x.rrd")
    assert not list(tmp_path.iterdir())


def test_results_are_plain_numpy():
    c = pfclab.run("scenario1-tracking", t_end=5.0)[0]
    import numpy as np

    assert isinstance(c.omega_0, np.ndarray) and c.omega_0.dtype == np.float64
    assert c.omega_0.shape == c.t.shape and not c.omega_0.flags.writeable
    assert set(c.signals) == set(pfclab.SIGNALS)
    assert str(c.verdict) in pfclab.VERDICTS
