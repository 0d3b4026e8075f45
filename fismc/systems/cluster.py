"""Runs on Dask distributed workers: a ``LocalCluster`` of this machine, or the scheduler
at an address (extra ``[cluster]``).

A run sent to a worker is the system itself, pickled (cloudpickle): its compiled
functions travel as their CasADi expressions and the recipe of their library
(`fismc.native.build.recipe`), so a worker on this machine loads the library from
the cache the first run built, and a worker elsewhere builds it once. The results
come back in the order of the work asked, whatever the order the workers finish
in: a study on Dask writes the bytes it writes locally.
"""

import contextlib
import sys
import threading

__all__ = ["SCHEDULERS", "check_scheduler", "dask_client", "dask_map", "start_method", "using"]

#: Where runs go: this process (threads over the compiled runs), or Dask workers.
SCHEDULERS = ("local", "dask")


def check_scheduler(scheduler, address):
    """A `ValueError` for a scheduler not in `SCHEDULERS`, or an address without ``"dask"``.

    Examples
    --------
    >>> check_scheduler("local", "tcp://10.0.0.1:8786")
    Traceback (most recent call last):
    ...
    ValueError: address is for scheduler="dask"; with scheduler="local" the runs stay here
    """
    if scheduler not in SCHEDULERS:
        raise ValueError(f"scheduler must be 'local' or 'dask', got {scheduler!r}")
    if address and scheduler != "dask":
        raise ValueError('address is for scheduler="dask"; with scheduler="local" the runs '
                         "stay here")  # fmt: skip


def start_method():
    """How to start local Dask workers: ``"fork"`` where it is safe, else ``"spawn"``.

    Forked workers start with fismc imported and its compiled loop loaded (0.1 s
    instead of 2 s: spawned workers import everything anew). Fork is safe only from
    a process with one thread, on Linux, and not from a Jupyter kernel (whose
    sockets a child must not inherit); anywhere else the workers are spawned.
    """
    if not sys.platform.startswith("linux") or threading.active_count() > 1:
        return "spawn"
    return "spawn" if "ipykernel" in sys.modules else "fork"


@contextlib.contextmanager
def dask_client(address=None):
    """A Dask ``Client``: of the scheduler at ``address``, else the one already open in
    this process (a study's, shared by the batches it runs), else of a ``LocalCluster``
    started here (one worker process per CPU) and closed after."""
    try:
        from dask.distributed import Client, LocalCluster, default_client
    except ImportError:
        raise RuntimeError('scheduler "dask" needs dask.distributed: pip install '
                           '"fismc[cluster]"') from None  # fmt: skip
    if address:
        with Client(address) as client:
            yield client
        return
    try:
        yield default_client()
        return
    except ValueError:  # no client open
        pass
    import dask

    with dask.config.set({"distributed.worker.multiprocessing-method": start_method()}):
        cluster = LocalCluster(processes=True, threads_per_worker=1)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


@contextlib.contextmanager
def using(scheduler="local", address=None):
    """Within it, a study's runs go where ``scheduler`` says: with ``"dask"``, one client
    (`dask_client`) that every batch and map of the study shares, so that a
    ``LocalCluster`` starts once; with ``"local"``, nothing changes.

    Examples
    --------
    >>> with using("local") as client:
    ...     client is None
    True
    """
    check_scheduler(scheduler, address)
    if scheduler == "local":
        yield None
        return
    with dask_client(address) as client:
        yield client


def dask_map(fn, items, address=None, shared=(), on_result=None):
    """``fn(*shared, item)`` for each of ``items`` on Dask workers, in the items' order.

    Parameters
    ----------
    fn : callable
    items : list
    address : str, optional
        As for `dask_client`.
    shared : tuple
        Arguments every call takes (a system), sent to each worker once.
    on_result : callable, optional
        ``on_result(index, result)`` as each call finishes, in the order they finish.

    Returns
    -------
    list
        The results, in the order of ``items``. On Ctrl-C the calls not finished are
        cancelled and the `KeyboardInterrupt` raised (``on_result`` has had the finished
        ones); a call's exception is raised once the others are cancelled.
    """
    from dask.distributed import as_completed

    with dask_client(address) as client:
        sent = [client.scatter(value, broadcast=True) for value in shared]
        futures = [client.submit(fn, *sent, item, pure=False) for item in items]
        index = {future.key: k for k, future in enumerate(futures)}
        results = [None] * len(items)
        try:
            for future in as_completed(futures):
                k = index[future.key]
                results[k] = future.result()
                if on_result is not None:
                    on_result(k, results[k])
        except BaseException:
            client.cancel(futures)
            raise
    return results
