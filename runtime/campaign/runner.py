"""``run_campaign(runs, store, client=None)``: the runs not stored yet, on the executor at hand.

``client`` is resolved late, when the campaign runs: a Dask client given,
else the current default client if ``distributed`` is in use in this
process, else the runs go one after the other in this process.  Either way
each finished batch's rows go to the store at once.
"""
from __future__ import annotations

import sys

from .local import run_here


def resolve_client(client=None):
    """``client``, else the default Dask client of this process, else None (run in process)."""
    if client is not None:
        return client
    distributed = sys.modules.get("distributed")    # never imported: no client can exist
    if distributed is None:
        return None
    try:
        return distributed.default_client()
    except ValueError:
        return None


def run_campaign(runs, store, client=None, *, batch_size: int | None = None, retries: int = 2,
                 on_rows=None, solver_output=None):
    """Run every run of ``runs`` whose id ``store`` lacks; returns ``store``.

    ``on_rows(rows)``, if given, sees each batch's rows after they are stored
    (progress bars, tuners).  Ctrl-C stops the campaign: the rows stored so
    far stay, and running it again with the same store does only the rest.
    """
    done = store.done()
    todo = [r for r in runs if r.run_id not in done]
    if len({r.run_id for r in runs}) != len(runs):
        raise ValueError("run ids must be distinct")

    def keep(rows):
        store.write(rows)
        if on_rows is not None:
            on_rows(rows)

    client = resolve_client(client)
    if not todo:
        return store
    if client is None:
        run_here(todo, keep, solver_output)
    else:
        from .dask import run_on_client

        run_on_client(todo, client, keep, batch_size=batch_size, retries=retries, solver_output=solver_output)
    return store
