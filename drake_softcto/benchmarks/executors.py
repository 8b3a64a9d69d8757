"""Where a benchmark's independent cases run: this machine or a Ray cluster.

``--executor local`` (the default) runs the cases in a process pool of
``workers`` processes on this machine (spawned, one BLAS thread each);
``--executor ray`` runs the same function on the same arguments as Ray
tasks of one CPU each, on a local Ray instance with ``workers`` CPUs, or
on an existing cluster (``--address``, e.g. ``ray://head:10001`` or
``auto``; every node needs this package installed, ``pip install
'drake-softcto[cluster]'``). Results come back as cases finish, in
either case the values the function returned: a campaign gives the same
rows either way (tested).
"""

from __future__ import annotations

import concurrent.futures as futures
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator, Sequence

EXECUTORS = ("local", "ray")


def _worker_init() -> None:
    # One BLAS thread per worker: the pool already fills the cores.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    # Ctrl-C is the parent's to handle: a worker that took it too would
    # print its own KeyboardInterrupt traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def check_executor(kind: str, address: str | None) -> None:
    """Raise ValueError naming the flag when ``kind`` or ``address`` is
    invalid, or Ray is missing for ``ray``."""
    if kind not in EXECUTORS:
        raise ValueError(f"--executor must be one of {', '.join(EXECUTORS)}"
                         f" (got {kind!r})")
    if address is not None and kind != "ray":
        raise ValueError("--address needs --executor ray")
    if kind == "ray":
        try:
            import ray  # noqa: F401
        except ImportError as error:
            raise ValueError("--executor ray needs Ray (pip install "
                             "'drake-softcto[cluster]')") from error


def run_unordered(function: Callable, arguments: Sequence[tuple],
                  executor: str = "local", workers: int = 2,
                  address: str | None = None) -> Iterator[tuple[int, object]]:
    """``(i, function(*arguments[i]))`` for every i, as each finishes
    (module docstring). ``function`` must be importable (module level)."""
    check_executor(executor, address)
    if executor == "ray":
        yield from _run_ray(function, arguments, workers, address)
        return
    context = multiprocessing.get_context("spawn")
    pool = futures.ProcessPoolExecutor(max_workers=max(1, workers),
                                       mp_context=context,
                                       initializer=_worker_init)
    try:
        pending = {pool.submit(function, *args): i
                   for i, args in enumerate(arguments)}
        for done in futures.as_completed(pending):
            yield pending[done], done.result()
    except BaseException:
        # Ctrl-C (or a failed case): stop now, not after the cases in
        # flight (the workers ignore SIGINT).
        processes = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        raise
    else:
        pool.shutdown(wait=True)


def _run_ray(function: Callable, arguments: Sequence[tuple], workers: int,
             address: str | None) -> Iterator[tuple[int, object]]:
    import ray

    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(num_cpus=max(1, workers), include_dashboard=False,
                     log_to_driver=False,
                     runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}})
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(function)
        pending = {task.remote(*args): i for i, args in enumerate(arguments)}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield pending.pop(ref), ray.get(ref)
    finally:
        if started:
            ray.shutdown()
