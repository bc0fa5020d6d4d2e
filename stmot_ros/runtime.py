"""Process-wide settings the entry points (``stmot``, ``stmot_node``) apply once at start; never at import.

The figures behind each setting are in docs/performance.md.
"""
from __future__ import annotations

import contextlib
from collections.abc import Iterator


def single_threaded_blas() -> None:
    """Run BLAS on one thread.

    The tracker's matrices are tiny (8x8 Kalman states, a 72-dimensional ILDA problem), so BLAS threads only
    compete with the executor and the other process for the cores, and their wake-ups show as latency spikes.
    """
    from threadpoolctl import threadpool_limits

    threadpool_limits(1, user_api="blas")


M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3   # glibc mallopt parameters (malloc.h)
LARGE_BUFFER_BYTES = 64 << 20                  # an image of up to 64 MB is served from the heap
TRIM_BYTES = 2 * LARGE_BUFFER_BYTES            # free heap kept by the process before glibc gives it back
PREFAULT_CHUNK_BYTES = 16 << 20                # prefault_heap touches the heap in chunks of this size
PREFAULT_MAX_BYTES = TRIM_BYTES - PREFAULT_CHUNK_BYTES  # more would be trimmed away as soon as it is freed
PREFAULT_DEFAULT_MB = 96  # the node's prefault_mb and the player's --prefault-mb: copies of a few 1080p frames


def reuse_large_buffers() -> bool:
    """Serve large allocations (decoded images, image messages) from the heap instead of fresh ``mmap`` pages.

    glibc maps every allocation above 128 KB afresh until a large free raises its threshold, so a process that
    decodes a 6 MB 1080p frame per step pays about 1500 page faults per frame. Fixing the mmap threshold at
    64 MB (and trimming only beyond 128 MB) keeps those buffers in the heap, where the next frame reuses them.
    Returns False where it does not apply (not glibc).
    """
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
        mallopt = libc.mallopt if libc is not None else None
    except (OSError, AttributeError):
        return False
    if mallopt is None:
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, LARGE_BUFFER_BYTES)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_BYTES))


def prefault_heap(nbytes: int) -> float:
    """Write ``nbytes`` of heap memory once and free it again, so that the first frames find it ready.

    Where memory is handed to the process lazily (a virtual machine that backs guest pages on first touch), the
    first large frames pay for fresh pages in a publisher's copy and again in the node, until the buffers come
    round again, and reach the node late. Touching the heap once at start-up moves that cost out of the stream:
    after :func:`reuse_large_buffers` the freed chunks stay in the heap (below its trim threshold), and later
    allocations are served from them.

    ``nbytes`` is rounded up to whole chunks of :data:`PREFAULT_CHUNK_BYTES` and must not exceed
    :data:`PREFAULT_MAX_BYTES`. Returns the seconds taken; call it once at start-up, after
    :func:`reuse_large_buffers` (without it each chunk would be mapped afresh and unmapped again: no effect).
    """
    import time

    import numpy as np

    if not 0 <= nbytes <= PREFAULT_MAX_BYTES:
        raise ValueError(f"prefault_heap: {nbytes} bytes is outside [0, {PREFAULT_MAX_BYTES}]")
    t0 = time.perf_counter()
    chunks = [np.ones(PREFAULT_CHUNK_BYTES, np.uint8) for _ in range(-(-nbytes // PREFAULT_CHUNK_BYTES))]
    del chunks
    return time.perf_counter() - t0


@contextlib.contextmanager
def sigterm_raises_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`KeyboardInterrupt` as Ctrl-C does.

    Commands that write outputs under temporary names clean them up on ``KeyboardInterrupt``; with this, ``kill``
    (or a supervisor stopping the process) leaves nothing half-written either. The previous handler is
    restored when the block ends. Call it from the main thread (where Python runs signal handlers).
    """
    import signal

    def on_term(_signum: int, _frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class StopRequest:
    """Set by SIGINT or SIGTERM inside :func:`stop_signals`: :attr:`signal` names the first one, None before."""

    def __init__(self) -> None:
        self.signal: str | None = None

    def __bool__(self) -> bool:
        return self.signal is not None


@contextlib.contextmanager
def stop_signals() -> Iterator[StopRequest]:
    """Within the block, SIGINT and SIGTERM only set the :class:`StopRequest` it yields; nothing is raised.

    A long-running process (the node) checks the request between steps and ends them cleanly: the step under
    way (a frame being tracked, a publisher being created) completes, so no exception cuts through code that
    holds middleware handles, and the process can exit 0 whenever the signal comes. Signals after the first
    change nothing (SIGKILL still ends the process at once). Python runs the handler in the main thread when
    control returns to the interpreter, so a loop blocked in C must wake up now and then (the node's poll
    timer) to see the request. The previous handlers are restored when the block ends; call it from the main
    thread.
    """
    import signal

    request = StopRequest()

    def on_signal(signum: int, _frame: object) -> None:
        if request.signal is None:
            request.signal = signal.Signals(signum).name

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield request
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
