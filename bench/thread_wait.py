#!/usr/bin/python3
"""How long each OpenMP thread of a run waited: the share of its `perf` samples in libgomp
(spinning or sleeping at a barrier while another thread ran serial work or a longer share).
Not a test; a diagnostic of where a run's second thread is lost. Record the run first:

    DRUMMIX_THREADS=2 perf record -F 499 -o run.data -- bin/drummix run --out OUT --duration 10 ...
    /usr/bin/python3 bench/thread_wait.py run.data            # runs `perf script` on it
    /usr/bin/python3 bench/thread_wait.py samples.txt         # or its output, -F tid,ip,sym,dso

YADE runs each O.run() in a thread of its own, and OpenMP gives each such thread its workers, so
a drum run has many short-lived threads. A thread that ran any of the engines' serial code (the
loop's rebuild bookkeeping, the collider's action, the container's insertions) is counted as a
master, every other thread with at least --min-samples samples as a worker; the process's first
thread (Python, between the runs) is left out. Prints, per role, the threads, their samples, the
share spent waiting, and the symbols whose share differs most between the roles (the serial
work, where the master's share is the larger).
"""
from __future__ import annotations

import argparse
import collections
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

# Symbols only a master runs (serial code between the parallel regions).
SERIAL_MARKERS = ("VerletInteractionLoop::mergeSide", "VerletInteractionLoop::reclassify", "GridCollider::action",
                  "VerletInteractionLoop::flushRecords", "VerletInteractionLoop::compactFused", "InteractionContainer::insert",
                  "_M_insert_unique")
WAIT_DSO = "libgomp"


@dataclass
class Role:
    threads: int = 0
    samples: int = 0
    waiting: int = 0
    symbols: collections.Counter = field(default_factory=collections.Counter)

    @property
    def wait_share(self) -> float:
        return self.waiting / self.samples if self.samples else 0.0


def parse(lines) -> list[tuple[int, str, str]]:
    """(tid, symbol, dso) of each sample line of `perf script -F tid,ip,sym,dso`."""
    out = []
    for line in lines:
        parts = line.split(None, 2)
        if len(parts) < 3 or not parts[0].isdigit():
            continue
        rest = parts[2].rstrip()
        sym, _, dso = rest.rpartition(" (")
        out.append((int(parts[0]), sym.strip() or rest, dso.rstrip(")")))
    return out


def roles(samples: list[tuple[int, str, str]], min_samples: int = 100) -> dict[str, Role]:
    """Masters and workers (see the module's text) with their samples, waits and symbols."""
    per = collections.defaultdict(list)
    for tid, sym, dso in samples:
        per[tid].append((sym, dso))
    first = min(per) if per else None
    out = {"master": Role(), "worker": Role()}
    for tid, rows in per.items():
        if tid == first or len(rows) < min_samples:
            continue
        master = any(any(m in sym for m in SERIAL_MARKERS) for sym, _ in rows)
        r = out["master" if master else "worker"]
        r.threads += 1
        r.samples += len(rows)
        r.waiting += sum(WAIT_DSO in dso for _, dso in rows)
        r.symbols.update(sym for sym, dso in rows if WAIT_DSO not in dso)
    return out


def report(r: dict[str, Role], top: int = 15) -> str:
    m, w = r["master"], r["worker"]
    lines = [f"{name}s: {x.threads} threads, {x.samples} samples, waiting {100 * x.wait_share:.1f} %"
             for name, x in (("master", m), ("worker", w))]
    if m.samples and w.samples:
        lines.append("largest master-minus-worker shares (serial work) [% of each role's samples]:")
        syms = set(m.symbols) | set(w.symbols)
        diff = sorted(syms, key=lambda s: -(m.symbols[s] / m.samples - w.symbols[s] / w.samples))
        for s in diff[:top]:
            lines.append(f"  {100 * (m.symbols[s] / m.samples - w.symbols[s] / w.samples):6.2f}  master {100 * m.symbols[s] / m.samples:5.2f}  "
                         f"worker {100 * w.symbols[s] / w.samples:5.2f}  {s[:90]}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("input", type=Path, help="perf.data (perf script is run on it) or the text of `perf script -F tid,ip,sym,dso`")
    ap.add_argument("--min-samples", type=int, default=100, help="threads with fewer samples are left out (default 100)")
    ap.add_argument("--top", type=int, default=15, help="symbols listed (default 15)")
    args = ap.parse_args(argv)
    if not args.input.is_file():
        ap.error(f"input {args.input}: no such file")
    if args.min_samples < 1 or args.top < 0:
        ap.error(f"--min-samples = {args.min_samples} (allowed: >= 1), --top = {args.top} (allowed: >= 0)")
    if args.input.suffix == ".data":
        proc = subprocess.run(["perf", "script", "-i", str(args.input), "-F", "tid,ip,sym,dso"], capture_output=True, text=True)
        if proc.returncode != 0:
            print(proc.stderr[-2000:], file=sys.stderr)
            return 1
        lines = proc.stdout.splitlines()
    else:
        lines = args.input.read_text().splitlines()
    print(report(roles(parse(lines), args.min_samples), args.top))
    return 0


if __name__ == "__main__":
    sys.exit(main())
