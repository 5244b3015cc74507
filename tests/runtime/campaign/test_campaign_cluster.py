"""Campaigns on a real Dask cluster: same rows whatever the workers, a killed worker, Ctrl-C."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pyarrow.parquet as pq
import pytest

pytest.importorskip("distributed")
from distributed import Client, LocalCluster  # noqa: E402

from mmgen.runtime.campaign import Store, campaign_from_toml, run_campaign  # noqa: E402
from support import canonical, small_campaign  # noqa: E402

PAPER_SIZED = textwrap.dedent("""\
    name = "paper-sized"
    [base]
    random = { robots = 4, links = 3, ellipses = 7, rods = 7 }
    [vary]
    seed = { range = [0, RUNS] }
    [run]
    end_time = 60.0
    """)


@pytest.fixture(scope="module")
def cluster_client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=50) as cluster, Client(cluster) as client:
        yield client


def test_rows_do_not_depend_on_the_number_of_workers(cluster_client, tmp_path, solver_dir):
    spec = campaign_from_toml(small_campaign(4, "[vary.scale]\ndelta = [1.0, 0.5]\n"))
    runs = spec.runs()
    here = run_campaign(runs, Store(tmp_path / "here", spec.columns), solver_output=solver_dir)
    one_per_task = run_campaign(runs, Store(tmp_path / "a", spec.columns), cluster_client, batch_size=1,
                                solver_output=solver_dir)
    batched = run_campaign(runs, Store(tmp_path / "b", spec.columns), cluster_client, batch_size=5,
                           solver_output=solver_dir)
    reference = canonical(here.rows())
    assert len(reference) == len(runs) == 16
    assert canonical(one_per_task.rows()) == reference
    assert canonical(batched.rows()) == reference
    workers = {r["worker"] for r in batched.rows()}
    assert len(workers) == 2, workers                    # both worker processes took part


def test_a_killed_worker_loses_and_duplicates_no_row(tmp_path, solver_dir):
    spec = campaign_from_toml(PAPER_SIZED.replace("RUNS", "24"))
    runs = spec.runs()
    reference = canonical(run_campaign(runs, Store(tmp_path / "here", spec.columns),
                                       solver_output=solver_dir).rows())
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=50) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)

        def kill_one(rows):
            if not killed:
                victim = next(pid for pid in pids.values() if pid != os.getpid())
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        store = run_campaign(runs, Store(tmp_path / "cluster", spec.columns), client, batch_size=1,
                             on_rows=kill_one, solver_output=solver_dir)
        assert killed and killed[0] not in client.run(os.getpid).values()
    rows = store.rows()
    ids = [r["run_id"] for r in rows]
    assert len(ids) == len(set(ids)) == len(runs)
    assert canonical(rows) == reference


def test_ctrl_c_keeps_the_rows_and_resume_finishes(tmp_path, solver_dir):
    from support import start, wait_until

    (tmp_path / "c.toml").write_text(PAPER_SIZED.replace("RUNS", "40"))
    out = tmp_path / "out"
    env = dict(os.environ, MMGEN_CACHE_DIR=str(solver_dir))
    mmgen = Path(sys.executable).parent / "mmgen"
    command = [str(mmgen), "campaign", str(tmp_path / "c.toml"), "-o", str(out), "--workers", "2",
               "--batch-size", "2"]
    # its own process group, interrupted as a terminal's Ctrl-C does it: every process of the group
    process = start(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                    start_new_session=True)
    try:
        wait_until(lambda: (out / "runs").is_dir() and any((out / "runs").glob("part-*.parquet")), process,
                   "the first part file")
        os.killpg(process.pid, signal.SIGINT)
        stdout, stderr = process.communicate(timeout=600)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "--resume" in stderr and "Traceback" not in stderr
    ids = pq.read_table(out / "runs").column("run_id").to_pylist()
    assert 0 < len(ids) < 40 and len(ids) == len(set(ids))
    resumed = subprocess.run(command + ["--resume", "-q"], capture_output=True, text=True, env=env, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    ids = pq.read_table(out / "runs").column("run_id").to_pylist()
    assert sorted(ids) == [f"{k:06d}" for k in range(40)]
