"""Campaign runs on Dask workers in this process, one of them with two threads, against serial runs.

A module of its own: gen_cluster runs its own event loop and wants no default client, so it must
not share a module (which the random test order shuffles) with a module-scoped cluster client.
"""
from __future__ import annotations

import pytest

pytest.importorskip("distributed")
from distributed.utils_test import cleanup, gen_cluster, loop, loop_in_thread  # noqa: E402,F401

from mmgen.runtime.campaign import campaign_from_toml, run_one  # noqa: E402
from support import canonical, small_campaign  # noqa: E402


@gen_cluster(client=True, nthreads=[("127.0.0.1", 2), ("127.0.0.1", 1)], timeout=600)
async def test_worker_threads_agree_with_serial_runs(c, s, a, b):
    """Workers in this process, one with two threads: shared solver state would show here.
    (Its timeout is only a hang guard: on a clean clone this test may build the solver.)"""
    spec = campaign_from_toml(small_campaign(3))
    runs = spec.runs()
    rows = await c.gather(c.map(run_one, runs))
    assert canonical(rows) == canonical(run_one(r) for r in runs)
