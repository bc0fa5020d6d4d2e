"""What the benchmark scripts share at their end: the Markdown and JSON files asked for, and one line and exit
code 2 for an error a user can cause (a bad input, a file that cannot be written)."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, Callable

from stmot_ros.errors import StmotError


def write_outputs(markdown_path: Path | None, markdown: str, json_path: Path | None, data: Any,
                  allow_nan: bool = True) -> None:
    """Write ``markdown`` and ``data`` (as indented JSON, NaN refused unless ``allow_nan``) where asked."""
    if markdown_path is not None:
        markdown_path.write_text(markdown, encoding="utf-8")
    if json_path is not None:
        json_path.write_text(json.dumps(data, indent=1, allow_nan=allow_nan) + "\n", encoding="utf-8")


def exit_code(name: str, body: Callable[[], int]) -> int:
    """``body()``'s exit code; for a StmotError or an OSError, one line ``name: ...`` on stderr and 2."""
    try:
        return body()
    except StmotError as e:
        print(f"{name}: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"{name}: cannot write {e.filename}: {e.strerror}", file=sys.stderr)
        return 2


def finish(lines: list[str], started: float, markdown_path: Path | None, json_path: Path | None,
           data: dict[str, Any]) -> None:
    """Print the report's Markdown ``lines`` and the seconds since ``started`` (``time.perf_counter``), and
    write them where asked, ``data`` with ``seconds`` added."""
    md = "\n".join(lines) + "\n"
    print()
    print(md)
    elapsed = time.perf_counter() - started
    print(f"total {elapsed:.0f} s")
    write_outputs(markdown_path, md, json_path, {**data, "seconds": elapsed})
