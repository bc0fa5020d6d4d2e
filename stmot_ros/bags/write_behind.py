"""A file whose writes a background thread makes, so that the caller goes on while the kernel copies them.

The MCAP writer hands its output over in large pieces (a chunk record of about 1 MiB, its message indexes,
the summary). Writing one into the page cache is a system call that releases the GIL, so a second thread can
make it while the writer builds the next chunk and computes its CRC (which releases the GIL as well). On a
1080p conversion that saved up to a tenth of the time, at 640x480 about nothing (docs/performance.md, "Bag
conversion"). The bag writer is the only user; any object with ``write``, ``flush``, ``close`` and
``fileno`` can be wrapped.

Rules, kept by :class:`WriteBehindFile`:

* writes are made in the order given, each once; ``tell()`` counts what was handed over;
* at most ``max_pending`` writes wait: a caller faster than the disk blocks instead of holding the file in
  memory;
* an error of a write (an ``OSError`` such as ENOSPC) is raised, as the same exception, from the next
  ``write``, ``flush`` or ``close``; what was handed over after it is not written;
* ``flush()`` returns once everything handed over is written and the file is flushed (so ``fileno()`` may
  then be fsynced); ``close()`` does that, then closes the file, and is idempotent.
"""
from __future__ import annotations

import queue
import threading
from typing import IO

MAX_PENDING = 4  # writes waiting for the thread: about 4 MiB with the bag writer's 1 MiB chunks

_FLUSH = object()  # a marker in the queue: the thread flushes the file when it reaches it
_STOP = object()   # the last item: the thread ends


class WriteBehindFile:
    """``file`` written by a background thread; see the module doc."""

    def __init__(self, file: IO[bytes], max_pending: int = MAX_PENDING) -> None:
        if max_pending < 1:
            raise ValueError(f"max_pending={max_pending}: must be >= 1")
        self._file = file
        self._position = file.tell()
        self._queue: queue.Queue[object] = queue.Queue(max_pending)
        self._error: BaseException | None = None
        self._stopping = False  # the end marker is queued: no more writes
        self.closed = False
        self._thread = threading.Thread(target=self._run, name=f"write-behind {getattr(file, 'name', '')}",
                                        daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            try:
                if item is _STOP:
                    return
                if self._error is None:
                    if item is _FLUSH:
                        self._file.flush()
                    else:
                        self._file.write(item)  # type: ignore[arg-type]
            except BaseException as e:  # handed to the caller by _check
                self._error = e
            finally:
                self._queue.task_done()

    def _check(self) -> None:
        if self._error is not None:
            raise self._error

    def _open(self) -> None:
        if self.closed or self._stopping:
            raise ValueError("write to a closed file")
        self._check()

    def write(self, data: bytes | bytearray | memoryview) -> int:
        """Hand ``data`` to the thread (copied first unless it is ``bytes``, which cannot change meanwhile)."""
        self._open()
        if type(data) is not bytes:
            data = bytes(data)
        self._queue.put(data)
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    def fileno(self) -> int:
        return self._file.fileno()

    def flush(self) -> None:
        """Wait until every write handed over is made and the file is flushed."""
        if self.closed or self._stopping:
            return
        self._queue.put(_FLUSH)
        self._queue.join()
        self._check()

    def close(self) -> None:
        """Make the writes, close the file (also after an error, and when interrupted while waiting for the
        thread) and raise the first error, if any."""
        if self.closed:
            return
        try:
            if not self._stopping:
                self._stopping = True
                self._queue.put(_STOP)
            self._thread.join()
        finally:
            self.closed = True
            try:
                self._file.close()
            except BaseException as e:
                if self._error is None:
                    self._error = e
        self._check()

    def __enter__(self) -> WriteBehindFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
