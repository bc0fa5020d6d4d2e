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
