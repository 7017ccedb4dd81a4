"""Time-step study: how large a fraction of the Rayleigh time the cohesive drum tolerates.

For each cohesion k, rolling model and dt fraction, one ``run_drum.py`` job settles a bed and
turns the drum for ``--duration`` s; the study records the settling (time, kinetic energy per
particle when rotation starts, with and without spin) and the Lacey index M(t). A case whose
particles leave the drum has failed. Jobs run ``--jobs`` at a time (one thread each), each into
its own folder under ``--dir``; finished cases are skipped on a re-run. ``report`` writes a
Markdown table (and the cases' light JSON) under ``--results``.

    bin/drummix timestep run --dir /tmp/timestep [--jobs 2] [--particles 2750 --length 0.03]
    bin/drummix timestep report --dir /tmp/timestep --results results
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .presets import ROLLING_MODELS, ParameterError, check_range
from .recorder import atomic_write_bytes, atomic_write_json, provenance, read_rows

REPO = Path(__file__).resolve().parents[2]
COHESIONS = (0.0, 1500.0, 4500.0)
FRACTIONS = (0.1, 0.15, 0.2, 0.25, 0.3)
REPORT_TIMES = (1.0, 2.0, 3.0, 4.0, 5.0)


@dataclass(frozen=True)
class Case:
    cohesion: float
    model: str
    fraction: float

    @property
    def name(self) -> str:
        return f"k{self.cohesion:g}_{self.model}_dt{self.fraction:g}"


def cases(cohesions=COHESIONS, models=ROLLING_MODELS, fractions=FRACTIONS) -> list[Case]:
    return [Case(k, m, f) for k, m, f in itertools.product(cohesions, models, fractions)]


def command(case: Case, out: Path, args: argparse.Namespace) -> list[str]:
    return [str(REPO / "bin" / "yade"), "-j", "1", "-n", "-x", str(REPO / "scripts" / "run_drum.py"), "--out", str(out),
            "--cohesion", f"{case.cohesion:g}", "--rolling-model", case.model, "--dt-fraction", f"{case.fraction:g}",
            "--dt-unchecked", "--duration", f"{args.duration:g}", "--particles", str(args.particles), "--length",
            f"{args.length:g}", "--baffles", "4", "--baffle-ratio", "0.5", "--no-states", "--vtk-interval", "0",
            "--snapshot-interval", f"{args.duration:g}", "--record-interval", "0.1", "--quiet"]


def summarise(case: Case, out: Path) -> dict[str, Any]:
    """The light result of one finished case (also of one that failed: its error)."""
    row: dict[str, Any] = dict(case=case.name, cohesion=case.cohesion, rolling_model=case.model, dt_fraction=case.fraction)
    params = out / "params.json"
    if params.exists():
        p = json.loads(params.read_text())
        row.update(dt=p["dt"], settle_time=p["settle_time"], settled=p["settled"],
                   settle_ke_per_particle=p["settle_ke_per_particle"],
                   settle_ke_total_per_particle=p.get("settle_ke_total_per_particle"))
    rows = read_rows(out / "timeseries.csv") if (out / "timeseries.csv").exists() else []
    lacey = {float(r["time"]): float(r["lacey"]) for r in rows if r.get("lacey") not in ("", None)}
    for t in REPORT_TIMES:
        near = [v for tt, v in lacey.items() if abs(tt - t) < 0.051]
        row[f"lacey_{t:g}s"] = near[0] if near else None
    row["kinetic_energy_last"] = float(rows[-1]["kinetic_energy"]) if rows else None
    summary = out / "summary.json"
    row["finished"] = summary.exists()
    if summary.exists():
        row["particle_steps_per_second"] = json.loads(summary.read_text()).get("particle_steps_per_second")
    log = out / "run.log"
    if not summary.exists() and log.exists():
        tail = [ln for ln in log.read_text(errors="replace").splitlines() if ln.strip()][-3:]
        row["error"] = " | ".join(tail)
    return row


def run(args: argparse.Namespace) -> int:
    root = Path(args.dir)
    root.mkdir(parents=True, exist_ok=True)
    todo = [c for c in cases(args.cohesion, args.model, args.fraction) if not (root / c.name / "summary.json").exists()]
    # Slowest first (small dt), so the two cores stay busy to the end.
    todo.sort(key=lambda c: c.fraction)
    running: list[tuple[Case, subprocess.Popen, float]] = []
    done = 0
    t0 = time.time()
    print(f"{len(todo)} case(s) to run, {args.jobs} at a time", flush=True)
    while todo or running:
        while todo and len(running) < args.jobs:
            c = todo.pop(0)
            out = root / c.name
            out.mkdir(parents=True, exist_ok=True)
            log = open(out / "run.log", "w")
            proc = subprocess.Popen(command(c, out, args), stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    env={**os.environ, "OMP_NUM_THREADS": "1"})
            running.append((c, proc, time.time()))
        time.sleep(2)
        for item in list(running):
            c, proc, start = item
            if proc.poll() is None:
                continue
            running.remove(item)
            done += 1
            row = summarise(c, root / c.name)
            state = "ok" if row["finished"] else f"FAILED ({row.get('error', 'exit %d' % proc.returncode)})"
            print(f"[{done}/{done + len(todo) + len(running)}] {c.name}: {state}, {time.time() - start:.0f} s "
                  f"(elapsed {time.time() - t0:.0f} s)", flush=True)
    return 0


def _fmt(v: Any, spec: str = ".3g") -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, spec) if isinstance(v, float) else str(v)


def report(args: argparse.Namespace) -> int:
    root, results = Path(args.dir), Path(args.results)
    rows = [summarise(c, root / c.name) for c in cases() if (root / c.name).exists()]
    check_range("dir", str(root), bool(rows), "a folder holding cases of `timestep run`")
    meta = json.loads(next((root / r["case"] / "params.json").read_text() for r in rows if (root / r["case"] / "params.json").exists()))
    atomic_write_json(results / "timestep" / "cases.json", dict(provenance(sys.argv), cases=rows,
                                                                  run_drum_parameters=meta.get("parameters")))
    head = ("| k [J/m³] | rolling | dt / T_R | settled | settle time [s] | KE/particle at rotation start [J] (with spin) | "
            + " | ".join(f"M({t:g} s)" for t in REPORT_TIMES) + " | finished |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in sorted(rows, key=lambda r: (r["cohesion"], r["rolling_model"], r["dt_fraction"])):
        lines.append(f"| {r['cohesion']:g} | {r['rolling_model']} | {r['dt_fraction']:g} | {_fmt(r.get('settled'))} | "
                     f"{_fmt(r.get('settle_time'))} | {_fmt(r.get('settle_ke_per_particle'))} ({_fmt(r.get('settle_ke_total_per_particle'))}) | "
                     + " | ".join(_fmt(r.get(f"lacey_{t:g}s"), ".3f") for t in REPORT_TIMES)
                     + f" | {'yes' if r['finished'] else 'no: ' + r.get('error', '')} |")
    table = "\n".join(lines) + "\n"
    atomic_write_bytes(results / "timestep" / "table.md", table.encode())
    print(table)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="drummix timestep", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the study's cases (skips finished ones)")
    r.add_argument("--dir", required=True, help="study folder (one sub-folder per case)")
    r.add_argument("--jobs", type=int, default=2, help="jobs at a time, one thread each")
    r.add_argument("--particles", type=int, default=2750, help="particles per case [-]")
    r.add_argument("--length", type=float, default=0.03, help="axial period of the drum [m]")
    r.add_argument("--duration", type=float, default=5.0, help="rotation time per case [s]")
    r.add_argument("--cohesion", type=float, nargs="+", default=list(COHESIONS), help="cohesion values k [J/m^3]")
    r.add_argument("--model", nargs="+", choices=ROLLING_MODELS, default=list(ROLLING_MODELS), help="rolling models")
    r.add_argument("--fraction", type=float, nargs="+", default=list(FRACTIONS), help="dt / T_R values [-]")
    q = sub.add_parser("report", help="write the table and the cases' light results")
    q.add_argument("--dir", required=True, help="study folder")
    q.add_argument("--results", default=str(REPO / "results"), help="results folder")
    args = p.parse_args(argv)
    try:
        if args.cmd == "run":
            check_range("jobs", args.jobs, args.jobs >= 1, ">= 1")
            check_range("duration", args.duration, args.duration > 0, "> 0 s")
            for f in args.fraction:
                check_range("fraction", f, 0 < f <= 0.3, "0 < dt/T_R <= 0.3")
            return run(args)
        return report(args)
    except ParameterError as exc:
        p.exit(2, f"{p.prog}: error: {exc}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
