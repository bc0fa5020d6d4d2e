"""Process-wide settings the entry points (``stmot``, ``stmot_node``) apply once at start; never at import."""
from __future__ import annotations


def single_threaded_blas() -> None:
    """Run BLAS on one thread.

    The tracker's matrices are tiny (8x8 Kalman states, a 72-dimensional ILDA problem), so BLAS threads only
    compete with the executor and the other process for the 2 cores. Measured in stmot_node: per-frame processing
    p99 24 ms with OpenBLAS' 2 threads against 6 ms with 1.
    """
    from threadpoolctl import threadpool_limits

    threadpool_limits(1, user_api="blas")


M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3   # glibc mallopt parameters (malloc.h)
LARGE_BUFFER_BYTES = 64 << 20                  # an image of up to 64 MB is served from the heap


def reuse_large_buffers() -> bool:
    """Serve large allocations (decoded images, image messages) from the heap instead of fresh ``mmap`` pages.

    glibc maps every allocation above 128 KB afresh until a large free raises its threshold, so a process that
    decodes a 6 MB 1080p frame per step pays ~1500 page faults per frame. Fixing the mmap threshold at 64 MB
    (and trimming only beyond 128 MB) keeps those buffers in the heap: ``stmot track`` on ADL-Rundle-6 went
    from 75 to 124 frames/s with decoding. Returns False where it does not apply (not glibc).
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
    return bool(mallopt(M_MMAP_THRESHOLD, LARGE_BUFFER_BYTES)) and bool(mallopt(M_TRIM_THRESHOLD,
                                                                              2 * LARGE_BUFFER_BYTES))
