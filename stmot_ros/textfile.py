"""``write_text_atomic``: the one way this project writes a text output (results, sidecars).

The text goes to a hidden temporary sibling, is flushed to disk and moved into place with ``os.replace``, so a
failed write leaves the previous file (or none), never a truncated one. The temporary file is created with mode
0666 and the kernel applies the umask (``tempfile.mkstemp`` would give 0600). Folders, devices and FIFOs are
never replaced (root could replace ``/dev/full`` with a regular file).
"""
from __future__ import annotations

import os
import secrets
from pathlib import Path

from stmot_ros.errors import OutputError

__all__ = ["write_text_atomic"]


def write_text_atomic(path: Path | str, text: str, what: str = "results") -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically. OutputError "``path``: cannot write ``what``: reason"
    when it cannot be written (no folder that can be made, no permission, disk full), or when ``path`` is a
    folder or not a regular file."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder, not a {what} file")
    if path.exists() and not path.is_file():
        raise OutputError(f"{path}: is not a regular file, not replaced by a {what} file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
    except OSError as e:
        raise OutputError(f"{path}: cannot write {what}: {e.strerror or e}") from e
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise OutputError(f"{path}: cannot write {what}: {e.strerror or e}") from e
        raise
