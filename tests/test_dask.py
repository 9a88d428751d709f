"""Campaigns on Dask: a 2-worker LocalCluster gives the serial results, also when a worker is killed mid-campaign."""

from __future__ import annotations

import json
import os
import shutil
import signal

import pytest

from design.library import ALL, NMPC, builtin
from rbsteer.campaign import run_campaign
from rbsteer.campaign_dask import batch_size, connect
from rbsteer.campaigns import supports
from rbsteer.cli import main

distributed = pytest.importorskip("dask.distributed")

pytestmark = pytest.mark.c

WORLD = dict(body_spread=0.1, noise=1e-3, tau_max=50.0, delay=1)
SAME = ("fraction_settled", "settle_time", "final_norm", "fraction_v_nonincreasing", "peak_tau", "bad_rc", "worst")


def _serial(name, **kw):
    return run_campaign(builtin(name), scheduler="threads", threads=1, keep_outcomes=True, **kw)


def _same(a, b):
    assert a.extra["outcomes"] == b.extra["outcomes"]  # every run, every field, bit for bit
    assert [r.index for r in b.extra["runs"]] == list(range(a.samples)) and a.extra["runs"] == b.extra["runs"]
    assert {k: getattr(a, k) for k in SAME} == {k: getattr(b, k) for k in SAME}


@pytest.fixture(scope="module")
def client():
    with connect(workers=2) as c:
        yield c


@pytest.mark.parametrize("name", ["smooth-steering", "paper-adaptive"])
def test_two_workers_give_the_serial_results(client, name):
    kw = dict(samples=24, seed=5, t_final=1.0, **WORLD)
    done = []
    rep = run_campaign(builtin(name), client=client, keep_outcomes=True, on_batch=lambda d, t: done.append((d, t)),
                       **kw)
    _same(_serial(name, **kw), rep)
    assert rep.executor.startswith("Dask cluster: 2 workers, ")
    assert done[-1] == (24, 24) and len(done) == len({d for d, _ in done}) > 1  # several batches, counted up


def test_batches_are_sized_for_the_work():
    assert batch_size(10_000, 20_000, 2) == 100  # 0.5 s of compute a batch at 250 ns a sample
    assert batch_size(24, 1_000, 2) == 3  # small campaigns: 4 batches a worker
    assert batch_size(1, 20_000, 8) == 1


def test_a_worker_killed_mid_campaign_costs_only_its_batch():
    kw = dict(samples=32, seed=9, t_final=2.0, **WORLD)
    serial = _serial("paper-adaptive", **kw)
    with connect(workers=2) as c:
        pids = sorted(c.run(os.getpid).values())
        killed = []

        def kill_one(done, total):
            if not killed:  # after the first batch: the other batches are queued or running on both workers
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        rep = run_campaign(builtin("paper-adaptive"), client=c, keep_outcomes=True, on_batch=kill_one, **kw)
        after = sorted(c.run(os.getpid).values())
    assert killed and killed[0] not in after  # the nanny started a new worker in its place
    _same(serial, rep)


def test_sweep_runs_every_builtin_on_a_local_cluster(capsys, monkeypatch, with_builtin_verdicts):
    """One command, every built-in design; one that is not a Design is named and skipped. The verdicts the NMPC
    programs' headers print come from the session's cache (`with_builtin_verdicts`): the test patches no check."""
    import design.library as library

    monkeypatch.setitem(library.ALL, "not-a-design", lambda plant=None: object())
    assert main(["sweep", "--samples", "4", "--t-final", "0.2", "--workers", "2", *(
        f"--{k.replace('_', '-')}={v}" for k, v in WORLD.items())]) == 0
    out, err = capsys.readouterr()
    runnable = [name for name in ALL if supports(builtin(name)) is None]
    for name in ALL:
        assert (f"{name}: 4 runs (c)" in out) == (name in runnable)
        assert (f"skipped {name}: " in out) == (name not in runnable)
    for name in NMPC:  # its runs go to harness processes of this one, not to the cluster
        assert f"{name}: 4 runs (c)" in out
    assert out.count("harness processes of the generated C") == len(NMPC)
    assert out.count("ran on: Dask LocalCluster: 2 workers") == len(runnable) - len(NMPC) >= 6
    assert "skipped not-a-design: not a Design (a object)" in out
    assert err == ""  # no progress bar off a terminal, no Dask logs


def test_sweep_json_for_several_designs(capsys):
    assert main(["sweep", "--design", "smooth-steering", "--design", "paper-known", "--samples", "3",
                 "--t-final", "0.2", "--scheduler", "threads", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["design"] for r in out["reports"]] == ["smooth-steering", "paper-known"] and out["skipped"] == {}


@pytest.mark.parametrize("argv, message", [
    (["sweep", "--design", "paper-known", "--scheduler", "nowhere"], "--scheduler must be threads, local or an"),
    (["sweep", "--design", "paper-known", "--backend", "casadi", "--scheduler", "local"], "--backend casadi"),
    (["sweep", "--design", "paper-known", "--scheduler", "threads", "--workers", "2"], "--workers sizes the"),
    (["sweep", "--out", "runs.jsonl"], "--out writes one design's runs"),
])
def test_dask_options_are_refused_in_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_an_unreachable_scheduler_is_one_line(capsys, monkeypatch):
    import rbsteer.campaign_dask as campaign_dask

    monkeypatch.setattr(campaign_dask, "CONNECT_TIMEOUT", 1.0)
    assert main(["sweep", "--design", "paper-known", "--samples", "1", "--t-final", "0.1",
                 "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler tcp://127.0.0.1:9: cannot reach it" in err


@pytest.mark.skipif(shutil.which("pgrep") is None, reason="needs pgrep (procps) to see the command's processes")
def test_ctrl_c_closes_the_local_cluster(tmp_path):
    """SIGINT to the command's process group (what a terminal's Ctrl-C does) mid-campaign: exit 130 with one
    line, and no worker process left behind."""
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-m", "rbsteer.cli", "sweep", "--design", "paper-known", "--samples",
                             "3000", "--t-final", "20", "--workers", "1"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True, cwd=tmp_path)

    def session():
        run = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True)
        return [int(p) for p in run.stdout.split()]

    deadline = time.monotonic() + 120
    while len(session()) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)  # the command, its resource tracker, the worker
    assert proc.poll() is None and len(session()) >= 3
    time.sleep(3)  # into the campaign's batches
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert (proc.returncode, err.decode()) == (130, "rbsteer: interrupted\n")
    for _ in range(50):
        if not session():
            break
        time.sleep(0.2)
    assert session() == []
