"""Re-run a finished drum run (a campaign case, published or not, or any run_drum.py folder)
from its params.json for its first seconds, and compare the new time series with the recorded
one row by row: a committed result checked on another machine, build or commit.

    bin/drummix reproduce results/study/cases/k4500_lb0.500_nb4_rpm10_s1 --until 2

The run gets every recorded option and, explicitly, the collider settings the run recorded
(so a run made when the scene's collider defaults were other ones is re-run with its own:
those settings change the summation order, hence the trajectory's rounding). One thread runs
bit for bit like one thread: rows then agree to every printed digit. Exit status 0 when every
compared row is identical, 1 when one differs (the largest differences named), 2 on bad input."""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .presets import ParameterError, check_range
from .recorder import read_rows

REPO = Path(__file__).resolve().parents[2]


def rerun_flags(params: dict[str, Any], out: Path, until: float) -> list[str]:
    """run_drum.py's command line that repeats the run recorded in params (a params.json) up to
    ``until`` seconds of rotation, into ``out``."""
    from .scene import COLLIDER_OPTIONS
    from .slurm import option_flags
    options = dict(params["parameters"])
    collider = params.get("collider") or {}
    options["collider_option"] = [f"{k}={collider[k]!r}" for k in COLLIDER_OPTIONS if k in collider]
    options.update(out=str(out), duration=until, quiet=True, resume=False)
    return option_flags(options)


@dataclass
class Comparison:
    rows: int = 0                      # rows compared (time <= until in both)
    identical: int = 0                 # rows equal in every column, as text
    worst: list[tuple[float, int, str, str, str]] = field(default_factory=list)  # (rel. difference, row, column, recorded, new)

    @property
    def same(self) -> bool:
        return self.rows > 0 and self.identical == self.rows


def compare(recorded: list[dict[str, str]], new: list[dict[str, str]], limit: float) -> Comparison:
    """Rows of the two series with a time up to ``limit`` seconds, column by column (the recorded columns)."""
    c = Comparison()
    a = [r for r in recorded if float(r["time"]) <= limit]
    b = [r for r in new if float(r["time"]) <= limit]
    diffs = []
    for i, (ra, rb) in enumerate(zip(a, b)):
        c.rows += 1
        same = True
        for col, va in ra.items():
            vb = rb.get(col)
            if va == vb:
                continue
            same = False
            try:
                fa, fb = float(va), float(vb)
                d = abs(fa - fb) / max(abs(fa), abs(fb), 1e-300)
            except (TypeError, ValueError):
                d = math.inf
            diffs.append((d, i, col, va, str(vb)))
        c.identical += same
    if len(a) != len(b):  # a shorter series: its missing rows differ
        c.rows = max(len(a), len(b))
        diffs.append((math.inf, min(len(a), len(b)), "(rows)", str(len(a)), str(len(b))))
    c.worst = sorted(diffs, reverse=True)[:5]
    return c


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="drummix reproduce", description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="folder of a finished run (params.json, timeseries.csv)")
    p.add_argument("--until", type=float, default=2.0, help="seconds of rotation to re-run and compare (default 2)")
    p.add_argument("--work", type=Path, default=None, help="folder for the new run (default: a temporary one, removed)")
    p.add_argument("--threads", type=int, default=None, help="OpenMP threads (default: those the run recorded)")
    return p


def main(argv: list[str] | None = None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    try:
        params_path, series_path = args.run / "params.json", args.run / "timeseries.csv"
        for f in (params_path, series_path):
            check_range("run", str(args.run), f.exists(), f"a finished run's folder (no {f.name} there)")
        params = json.loads(params_path.read_text())
        recorded = read_rows(series_path)
        recorded_until = float(recorded[-1]["time"]) if recorded else 0.0
        check_range("until", args.until, math.isfinite(args.until) and 0 < args.until <= recorded_until,
                    f"0 < until <= {recorded_until:.6g} s (the recorded series' last row)")
        threads = args.threads if args.threads is not None else int(params.get("threads", 1))
        check_range("threads", threads, threads >= 1, ">= 1")
        work = args.work.resolve() if args.work else None
        # A row is recorded at the first step past each multiple of the interval: compare the rows
        # to half an interval past `until`, and run a little beyond (its final row falls outside).
        interval = float(params["parameters"].get("record_interval", 0.1))
        limit, past = args.until + 0.5 * interval, args.until + 0.75 * interval
        rerun_flags(params, Path("check"), past)  # an option this checkout does not know: refused here
    except (ParameterError, ValueError, KeyError) as exc:
        ap.exit(2, f"error: {exc}\n")
    with tempfile.TemporaryDirectory() as tmp:
        out = (work or Path(tmp)) / "rerun"
        flags = rerun_flags(params, out, past)
        cmd = [str(REPO / "bin" / "yade"), "-n", "-j", str(threads), "-x", str(REPO / "scripts" / "run_drum.py"), *flags]
        print(f"re-running {args.run} to {args.until:g} s: {' '.join(cmd[5:])}", flush=True)
        proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              env=dict(os.environ, OMP_NUM_THREADS=str(threads)))
        if proc.returncode != 0:
            print(proc.stderr[-3000:], file=sys.stderr)
            print(f"error: the re-run failed (exit {proc.returncode})", file=sys.stderr)
            return 2
        c = compare(recorded, read_rows(out / "timeseries.csv"), limit)
    ran = f"recorded at {params.get('commit', '?')[:7]}"
    if c.same:
        print(f"identical: {c.rows} rows to {args.until:g} s, every column ({ran})")
        return 0
    print(f"different: {c.identical} of {c.rows} rows identical ({ran}); largest differences:")
    for d, row, col, va, vb in c.worst:
        print(f"  row {row} {col}: recorded {va}, now {vb} (relative {d:.3g})")
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
