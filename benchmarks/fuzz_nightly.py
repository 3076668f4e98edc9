"""Nightly-style fuzzing run (issue 8 item 5): every hypothesis property with the ``nightly`` profile.

Runs ``pytest test/test_fuzz.py test/test_fuzz_summary.py`` with ``HYPOTHESIS_PROFILE=nightly``
(10,000 examples per property; the launch-summary property, which simulates and summarises a whole
drop per example, runs 1/50 of that) and ``--hypothesis-show-statistics``, then writes a table of
examples tried (passing / failing / invalid) and time per property, and the pytest outcome.

    .venv/bin/python benchmarks/fuzz_nightly.py [--out benchmarks/results/fuzz_nightly.txt] [--profile nightly]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FILES = ["test/test_fuzz.py", "test/test_fuzz_summary.py"]


def parse_statistics(text: str) -> list[tuple[str, int, int, int, float]]:
    """(test, passing, failing, invalid, seconds) per property from --hypothesis-show-statistics."""
    rows = []
    for block in re.split(r"\n(?=test/\S+::\S+:)", text):
        m = re.match(r"(test/\S+::(\S+)):", block)
        if not m:
            continue
        passing = failing = invalid = 0
        secs = 0.0
        for p, f, i in re.findall(r"(\d+) passing, (\d+) failing, and (\d+) invalid", block):
            passing, failing, invalid = passing + int(p), failing + int(f), invalid + int(i)
        for s in re.findall(r"phase \(([\d.]+) seconds\)", block):
            secs += float(s)
        rows.append((m.group(2), passing, failing, invalid, secs))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "fuzz_nightly.txt"))
    ap.add_argument("--profile", default="nightly")
    args = ap.parse_args()
    env = dict(os.environ, HYPOTHESIS_PROFILE=args.profile, PYTHONPATH=str(REPO))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o", "timeout=0",
                           "--hypothesis-show-statistics", *FILES], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=6 * 3600)
    wall = time.perf_counter() - t0
    rows = parse_statistics(proc.stdout)
    summary = [ln for ln in proc.stdout.splitlines() if re.search(r"\d+ (passed|failed)", ln)]
    lines = [
        f"# fuzz_nightly: HYPOTHESIS_PROFILE={args.profile}, Python {platform.python_version()}, "
        f"{os.cpu_count()} cpu(s) shared; wall {wall:.0f} s",
        "# command: .venv/bin/python benchmarks/fuzz_nightly.py",
        "",
        f"{'property':<78} {'passing':>8} {'failing':>8} {'invalid':>8} {'seconds':>8}",
    ]
    for name, p, f, i, s in rows:
        lines.append(f"{name:<78} {p:>8d} {f:>8d} {i:>8d} {s:>8.1f}")
    total = sum(r[1] + r[2] for r in rows)
    lines += ["", f"valid examples run in total: {total}", f"pytest: {summary[-1].strip() if summary else '?'}"]
    if proc.returncode != 0:
        fails = [ln for ln in proc.stdout.splitlines() if ln.startswith(("FAILED", "E "))][:40]
        lines += ["", "failures:", *fails]
    text = "\n".join(lines) + "\n"
    print(text)
    Path(args.out).write_text(text)
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
