"""A busy core: timing measured while another process computes.

:func:`busy_core` runs a spawned process that spins (floating-point work,
no sleep) until the ``with`` block ends, so that what runs inside it
shares the machine with one fully loaded core (``softcto mpc --load``).
"""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Iterator


def _spin(stop) -> None:  # pragma: no cover - runs in the child
    x = 0.0
    while not stop.is_set():
        for i in range(100_000):
            x = (x + i * 1e-9) * 0.999999


@contextlib.contextmanager
def busy_core() -> Iterator[None]:
    """One other process at 100 % of a core for the block's duration."""
    context = multiprocessing.get_context("spawn")
    stop = context.Event()
    process = context.Process(target=_spin, args=(stop,), daemon=True)
    process.start()
    try:
        yield
    finally:
        stop.set()
        process.join(timeout=10.0)
        if process.is_alive():
            process.terminate()
