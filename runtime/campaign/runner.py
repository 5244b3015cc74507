"""``run_campaign(runs, store, client=None)``: the runs not stored yet, here or on the given cluster.

The executor is what the caller names, nothing else: a Dask client runs the
campaign on its cluster; ``None`` runs it one run after the other in this
process (``mmgen campaign --workers 0``).  A default client that happens to
exist in the process (any ``Client(...)`` made earlier, by the caller or a
library) is never picked up: the same call must not run here in one session
and on some cluster in another.  The command line's default, a local
cluster of one worker per core, is made by the command and passed in
(``mmgen.runtime.campaign.dask.local_cluster``).  Either way each finished
batch's rows go to the store at once.
"""
from __future__ import annotations

from mmgen.runtime.campaign.local import run_here


def resolve_client(client=None):
    """The executor of ``client`` (see the module docstring): a Dask client, or None for this process."""
    if client is None:
        return None
    if not all(callable(getattr(client, name, None)) for name in ("map", "cancel", "scheduler_info")):
        raise TypeError(f"client: expected a distributed.Client or None, got {client!r}")
    return client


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
        from mmgen.runtime.campaign.dask import run_on_client

        run_on_client(todo, client, keep, batch_size=batch_size, retries=retries, solver_output=solver_output)
    return store
