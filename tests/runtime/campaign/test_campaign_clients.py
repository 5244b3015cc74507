"""Which Dask client a campaign uses: the one it is given, never one it finds.

(Its own module: the module-scoped client of test_campaign_cluster is the
process's default client while that module runs, and these tests need a
process without one, then with one they must ignore.)
"""
from __future__ import annotations

import pytest

pytest.importorskip("distributed")
from distributed import Client, LocalCluster, default_client  # noqa: E402

from mmgen.runtime.campaign import Store, campaign_from_toml, resolve_client, run_campaign  # noqa: E402
from mmgen.runtime.campaign.local import worker_name  # noqa: E402
from support import canonical, small_campaign  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=50) as cluster:
        yield cluster


def _no_default_client() -> bool:
    try:
        default_client()
    except ValueError:
        return True
    return False


def test_a_client_that_is_not_the_default_runs_the_campaign(cluster, tmp_path, solver_dir):
    spec = campaign_from_toml(small_campaign(2))
    runs = spec.runs()
    with Client(cluster, set_as_default=False) as client:
        assert _no_default_client()
        store = run_campaign(runs, Store(tmp_path / "s", spec.columns), client, solver_output=solver_dir)
        workers = set(client.run(worker_name).values())
    assert {r["worker"] for r in store.rows()} <= workers and len(store.rows()) == len(runs)
    here = run_campaign(runs, Store(tmp_path / "here", spec.columns), solver_output=solver_dir)
    assert canonical(store.rows()) == canonical(here.rows())


def test_no_client_runs_here_even_when_a_default_client_exists(cluster, tmp_path, solver_dir):
    spec = campaign_from_toml(small_campaign(1))
    with Client(cluster) as client:
        assert default_client() is client
        assert resolve_client(None) is None
        store = run_campaign(spec.runs(), Store(tmp_path / "s", spec.columns), solver_output=solver_dir)
    assert {r["worker"] for r in store.rows()} == {worker_name()}


def test_anything_else_as_a_client_is_refused_in_one_line():
    with pytest.raises(TypeError, match="expected a distributed.Client or None, got 'tcp://head:8786'"):
        resolve_client("tcp://head:8786")
