"""Re-run a finished drum run (a campaign case, published or not, or any run_drum.py folder)
from its params.json for its first seconds, and compare the new time series with the recorded
one row by row: a committed result checked on another machine, build or commit.

    bin/drummix reproduce results/study/cases/k4500_lb0.500_nb4_rpm10_s1 --until 2

The re-run gets every recorded option and, explicitly, the collider settings the run recorded
(a run made when the scene's collider defaults were other ones is re-run with its own: those
settings change the order in which forces are summed, hence the trajectory's rounding). With
the same physics code and build flags, a one-thread run repeats bit for bit, so the rows agree
to every printed digit. Exit status: 0 every compared row identical; 1 a row differs (the
largest differences named); 2 bad input, a recorded setting this checkout does not know, or a
re-run that failed."""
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

Difference = tuple[float, int, str, str, str]  # (relative difference, record, column, recorded, new)


PREDATING = {"sortInterval": 0}


def collider_flags(params: dict[str, Any]) -> list[str]:
    """The recorded collider settings as --collider-option values; a setting this checkout does
    not know is refused (ParameterError), and so is a record without the settings it now has
    (the re-run would silently take today's defaults for them)."""
    from .scene import COLLIDER_OPTIONS, collider_options
    # Settings added since a record was made, with the value its run had (GridCollider sorted
    # nothing before sortInterval existed).
    collider = {**PREDATING, **{k: v for k, v in (params.get("collider") or {}).items() if k != "class"}}
    unknown = sorted(set(collider) - set(COLLIDER_OPTIONS))
    missing = sorted(set(COLLIDER_OPTIONS) - set(collider))
    if unknown:
        raise ParameterError(f"collider settings {', '.join(unknown)} recorded, which this checkout does not know "
                             f"(allowed: {', '.join(COLLIDER_OPTIONS)})")
    if missing:
        raise ParameterError(f"collider settings {', '.join(missing)} not recorded (allowed: a record of every one; "
                             "the re-run would take today's defaults for them)")
    values = [f"{k}={collider[k]!r}" for k in COLLIDER_OPTIONS]
    collider_options(values)  # their ranges, before any run
    return values


def rerun_flags(params: dict[str, Any], out: Path, duration: float) -> list[str]:
    """run_drum.py's command line that repeats the run recorded in params (a params.json) for
    ``duration`` seconds of rotation, into ``out``."""
    from .slurm import option_flags
    options = dict(params["parameters"])
    options["collider_option"] = collider_flags(params)
    options.update(out=str(out), duration=duration, quiet=True, resume=False)
    return option_flags(options)


@dataclass
class Comparison:
    """Two time series compared row by row up to a record."""
    rows: int = 0                     # rows compared (the longer series' count up to the record)
    identical: int = 0                # rows equal in every column, as printed
    worst: list[Difference] = field(default_factory=list)

    @property
    def same(self) -> bool:
        return self.rows > 0 and self.identical == self.rows


def compare(recorded: list[dict[str, str]], new: list[dict[str, str]], last_record: int) -> Comparison:
    """Rows 0 .. last_record (by the ``record`` column) of both series, column by column (the
    recorded columns); a row missing from either counts as different."""
    a = [r for r in recorded if int(r["record"]) <= last_record]
    b = [r for r in new if int(r["record"]) <= last_record]
    c = Comparison(rows=max(len(a), len(b)))
    diffs: list[Difference] = []
    for ra, rb in zip(a, b):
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
            diffs.append((math.inf if math.isnan(d) else d, int(ra["record"]), col, va, str(vb)))
        c.identical += same
    if len(a) != len(b):
        diffs.append((math.inf, min(len(a), len(b)), "(rows)", f"{len(a)} rows", f"{len(b)} rows"))
    c.worst = sorted(diffs, key=lambda x: x[0], reverse=True)[:5]
    return c


def parser() -> argparse.ArgumentParser:
    """The command line of ``bin/drummix reproduce``."""
    p = argparse.ArgumentParser(prog="drummix reproduce", description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="folder of a finished run (params.json, timeseries.csv)")
    p.add_argument("--until", type=float, default=2.0,
                   help="seconds of rotation to re-run and compare: the records up to it (default 2)")
    p.add_argument("--work", type=Path, default=None, help="folder for the new run (default: a temporary one, removed)")
    p.add_argument("--threads", type=int, default=None, help="OpenMP threads (default: those the run recorded)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Check the arguments and the record, re-run, compare; the exit status of the module docstring."""
    from .main import last_record
    ap = parser()
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            for name in ("params.json", "timeseries.csv"):
                if not (args.run / name).exists():
                    raise ParameterError(f"run={str(args.run)!r} is not a finished run's folder (no {name} there)")
            params = json.loads((args.run / "params.json").read_text())
            recorded = read_rows(args.run / "timeseries.csv")
            interval = float(params["parameters"]["record_interval"])
            last_recorded = int(recorded[-1]["record"]) if recorded else 0
            last = last_record(args.until, interval) if math.isfinite(args.until) else -1
            check_range("until", args.until, 1 <= last <= last_recorded,
                        f"{interval:g} to {last_recorded * interval:g} s (from one record to the recorded series' last)")
            threads = args.threads if args.threads is not None else int(params.get("threads", 1))
            check_range("threads", threads, threads >= 1, ">= 1")
            out = (args.work.resolve() if args.work else Path(tmp)) / "rerun"
            flags = rerun_flags(params, out, args.until)  # every option known and in range, before any run
        except (ParameterError, ValueError, KeyError, TypeError, OSError) as exc:
            ap.exit(2, f"error: {exc}\n")
        if not (REPO / "build" / "yade.env").exists():
            subprocess.run(["bash", str(REPO / "scripts" / "setup.sh")], check=True)
        cmd = [str(REPO / "bin" / "yade"), "-n", "-j", str(threads), "-x", str(REPO / "scripts" / "run_drum.py"), *flags]
        print(f"re-running {args.run} to record {last} ({args.until:g} s): {' '.join(cmd[5:])}", flush=True)
        try:
            proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                                  env=dict(os.environ, OMP_NUM_THREADS=str(threads)))
            if proc.returncode != 0:
                raise RuntimeError(f"the re-run failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
            c = compare(recorded, read_rows(out / "timeseries.csv"), last)
        except (RuntimeError, OSError, ValueError, KeyError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    ran = f"recorded at {str(params.get('commit', '?'))[:7]}"
    if c.same:
        print(f"identical: {c.rows} rows to {args.until:g} s, every column ({ran})")
        return 0
    print(f"different: {c.identical} of {c.rows} rows identical ({ran}); largest differences:")
    for d, record, col, va, vb in c.worst:
        print(f"  record {record} {col}: recorded {va}, now {vb} (relative {d:.3g})")
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
