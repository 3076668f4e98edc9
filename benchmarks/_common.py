"""What the micro-benchmarks share: best-of timing and writing the table they print.

``best_of`` times a callable ``repeat`` times and keeps the fastest run (the usual estimate of the
cost on a shared machine: other work only ever adds time), as wall seconds and this process's CPU
seconds.  ``emit`` prints a table and, with ``--out``, writes the same text to a file.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Timing:
    wall_s: float  # fastest wall-clock time of one run
    cpu_s: float  # fastest CPU time of this process over one run
    result: Any  # what the last run returned


def best_of(fn: Callable[[], Any], repeat: int, before: Callable[[], Any] | None = None) -> Timing:
    """Run ``fn`` ``repeat`` (>= 1) times, ``before`` (untimed) ahead of each run; the best times."""
    if repeat < 1:
        raise ValueError("repeat must be >= 1")
    wall = cpu = float("inf")
    out = None
    for _ in range(repeat):
        if before is not None:
            before()
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        cpu = min(cpu, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - w0)
    return Timing(wall, cpu, out)


def parser(doc: str, size_flag: str, size_default: int, repeat: int = 3) -> argparse.ArgumentParser:
    """The micro-benchmarks' command line: a size, ``--repeat`` and ``--out``."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument(size_flag, type=int, default=size_default)
    ap.add_argument("--repeat", type=int, default=repeat)
    ap.add_argument("--out", type=Path, default=None, help="also write the table to this file")
    return ap


def emit(lines: list[str], out: Path | None) -> str:
    """Print the table; also write it to ``out`` when given.  Returns the text."""
    text = "\n".join(lines)
    print(text)
    if out is not None:
        Path(out).write_text(text + "\n")
    return text
