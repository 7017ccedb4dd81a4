"""Parametric campaigns: cohesion x baffle-length (x count, rpm, repeats) sweeps through
``bin/yade-batch``, resumable, aggregated into results/.

    bin/drummix campaign run SWEEP.toml --dir DIR [-j JOBS]    # (re)start; skips finished
    bin/drummix campaign run SWEEP.toml --dir DIR --backend slurm [--partition P] [--time-limit T]
    bin/drummix campaign status --dir DIR                      # done / running / left
    bin/drummix campaign aggregate --dir DIR --results results # summary.csv and figures

A sweep file is TOML with these keys (all optional; defaults: the paper's sweep)::

    cohesion = [0, 1500, 4500]          # J/m^3
    baffle_ratio = [0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75]   # L_b/R
    baffle_count = [4]
    rpm = [10]                          # rev/min
    repeats = 1                         # packings with seeds 1..repeats
    max_time = 60.0                     # s, time cap of one case
    stop_when_mixed = 2.0               # s above the threshold that ends a case (0: never)
    threshold = 0.9
    checkpoint_interval = 2.0           # s of simulated time
    [options]                           # any other run_drum.py option, e.g. particles = 5500
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import slurm
from .presets import ParameterError, check_range
from .recorder import atomic_write_bytes, atomic_write_json, provenance, read_rows

REPO = Path(__file__).resolve().parents[2]
LIST_KEYS = {"cohesion": float, "baffle_ratio": float, "baffle_count": int, "rpm": float}
SCALAR_KEYS = {"repeats": int, "max_time": float, "stop_when_mixed": float, "threshold": float,
               "checkpoint_interval": float}


@dataclass(frozen=True)
class Sweep:
    cohesion: tuple[float, ...] = (0.0, 1500.0, 4500.0)
    baffle_ratio: tuple[float, ...] = (0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75)
    baffle_count: tuple[int, ...] = (4,)
    rpm: tuple[float, ...] = (10.0,)
    repeats: int = 1
    max_time: float = 60.0
    stop_when_mixed: float = 2.0
    threshold: float = 0.9
    checkpoint_interval: float = 2.0
    options: dict = field(default_factory=dict)

    def validate(self) -> None:
        from .main import parser
        for key in LIST_KEYS:
            check_range(key, list(getattr(self, key)), len(getattr(self, key)) > 0, "a non-empty list")
        for k in self.cohesion:
            check_range("cohesion", k, k >= 0, ">= 0 J/m^3")
        for r in self.baffle_ratio:
            check_range("baffle_ratio", r, 0 <= r < 1, "0 <= L_b/R < 1")
        for n in self.baffle_count:
            check_range("baffle_count", n, n >= 1, ">= 1 (L_b/R = 0 is the no-baffle case)")
        for w in self.rpm:
            check_range("rpm", w, w > 0, "> 0 rev/min")
        check_range("repeats", self.repeats, self.repeats >= 1, ">= 1")
        check_range("max_time", self.max_time, self.max_time > 0, "> 0 s")
        check_range("stop_when_mixed", self.stop_when_mixed, self.stop_when_mixed >= 0, ">= 0 s")
        check_range("checkpoint_interval", self.checkpoint_interval, self.checkpoint_interval >= 0, ">= 0 s")
        known = {a.dest for a in parser()._actions} - {"help", "out"}
        for k in self.options:
            check_range(f"options.{k}", k, k in known - set(LIST_KEYS) - {"cohesion", "baffles", "rpm", "seed"},
                        "a run_drum.py option other than the swept ones: " + ", ".join(sorted(known)))

    def cases(self) -> list[dict[str, Any]]:
        """One dict per job; L_b/R = 0 appears once per cohesion and rpm (no baffles)."""
        out, seen = [], set()
        for k, r, n, w, s in itertools.product(self.cohesion, self.baffle_ratio, self.baffle_count, self.rpm,
                                               range(1, self.repeats + 1)):
            n = 0 if r == 0 else n
            name = f"k{k:g}_lb{r:.3f}_nb{n}_rpm{w:g}_s{s}"
            if name in seen:
                continue
            seen.add(name)
            out.append(dict(description=name, cohesion=k, baffle_ratio=r, baffles=n, rpm=w, seed=s))
        return out


def load_sweep(path: str | os.PathLike | None) -> Sweep:
    """Parse and validate a sweep file; refuses unknown keys, empty lists and bad values."""
    if path is None:
        data: dict = {}
    else:
        try:
            data = tomllib.loads(Path(path).read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ParameterError(f"sweep file {path}: {exc}") from exc
    kw: dict[str, Any] = {}
    for key, value in data.items():
        if key in LIST_KEYS:
            vals = value if isinstance(value, list) else [value]
            try:
                kw[key] = tuple(LIST_KEYS[key](v) for v in vals)
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"sweep key {key}={value!r}: {exc}") from exc
        elif key in SCALAR_KEYS:
            kw[key] = SCALAR_KEYS[key](value)
        elif key == "options" and isinstance(value, dict):
            kw[key] = dict(value)
        else:
            allowed = ", ".join(sorted([*LIST_KEYS, *SCALAR_KEYS, "options"]))
            raise ParameterError(f"sweep file {path}: unknown key {key!r} (allowed: {allowed})")
    sweep = Sweep(**kw)
    sweep.validate()
    return sweep


def case_status(case_dir: Path) -> str:
    if (case_dir / "summary.json").exists():
        return "done"
    if (case_dir / "params.json").exists():
        return "started"
    return "left"


def fixed_options(sweep: Sweep) -> dict[str, Any]:
    """run_drum.py options (by argparse dest) every case of the sweep shares."""
    return dict(duration=sweep.max_time, stop_when_mixed=sweep.stop_when_mixed, threshold=sweep.threshold,
                checkpoint_interval=sweep.checkpoint_interval, quiet=True, **sweep.options)


def write_table(sweep: Sweep, cases: list[dict], root: Path) -> Path:
    """A yade-batch table of the unfinished cases (values are Python literals)."""
    fixed = fixed_options(sweep)
    cols = ["description", "cohesion", "baffle_ratio", "baffles", "rpm", "seed", "out", *fixed]
    lines = [" ".join(cols)]
    for c in cases:
        vals = [c["description"], *(repr(c[k]) for k in cols[1:6]), repr(str(root / "cases" / c["description"])),
                *(repr(v) for v in fixed.values())]
        lines.append(" ".join(vals))
    path = root / "cases.table"
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path


def status_line(sweep: Sweep, root: Path, t_start: float, done_at_start: int) -> str:
    st = [case_status(root / "cases" / c["description"]) for c in sweep.cases()]
    done, started = st.count("done"), st.count("started")
    left = len(st) - done - started
    new = done - done_at_start
    elapsed = time.time() - t_start
    eta = f"{elapsed / new * (len(st) - done):.0f} s" if new > 0 else "unknown"
    return f"campaign {root}: {done} done, {started} running or interrupted, {left} left of {len(st)}; ETA {eta}"


def run(sweep: Sweep, root: Path, jobs: int, poll: float = 30.0, job_threads: int = 1) -> int:
    """Run every unfinished case through bin/yade-batch; finished ones are skipped, interrupted
    ones continue from their checkpoints."""
    root.mkdir(parents=True, exist_ok=True)
    atomic_write_json(root / "sweep.json", dict(provenance(sys.argv), sweep=sweep.__dict__))
    todo = [c for c in sweep.cases() if case_status(root / "cases" / c["description"]) != "done"]
    done0 = len(sweep.cases()) - len(todo)
    print(status_line(sweep, root, time.time(), done0), flush=True)
    if not todo:
        return 0
    table = write_table(sweep, todo, root)
    cmd = [str(REPO / "bin" / "yade-batch"), "-j", str(jobs), "--job-threads", str(job_threads), "--disable-pynotify",
           "--log", str(root / "logs" / "@.log"), str(table), str(REPO / "scripts" / "run_drum.py")]
    (root / "logs").mkdir(exist_ok=True)
    t0 = time.time()
    with open(root / "logs" / "yade-batch.out", "ab") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=root, stdin=subprocess.DEVNULL)
        while proc.poll() is None:
            time.sleep(poll)
            print(status_line(sweep, root, t0, done0), flush=True)
    print(status_line(sweep, root, t0, done0), flush=True)
    failed = [c["description"] for c in todo if case_status(root / "cases" / c["description"]) != "done"]
    if failed:
        print(f"not finished: {', '.join(failed)} (logs in {root / 'logs'}; run again to resume)", file=sys.stderr)
        return 1
    return 0


def run_slurm(sweep: Sweep, root: Path, opts: slurm.SlurmOptions, retry_failed: bool = False) -> int:
    """Submit the unfinished cases as one SLURM job array and return (the cluster runs them).
    Cases queued or running already, finished ones and (unless retry_failed) failed ones are
    not submitted; interrupted ones continue from their checkpoints."""
    opts.validate()
    root.mkdir(parents=True, exist_ok=True)
    atomic_write_json(root / "sweep.json", dict(provenance(sys.argv), sweep=sweep.__dict__))
    cases = sweep.cases()
    states = slurm.case_states(root, [c["description"] for c in cases])
    skip = {"done", "running", "pending"} | (set() if retry_failed else {"failed"})
    todo = [c for c in cases if states[c["description"]] not in skip]
    for c in cases:
        if states[c["description"]] == "failed" and not retry_failed:
            log = slurm.failed_log(root, c["description"])
            print(f"failed: {c['description']} (exit {slurm.exit_code(root, c['description'])}; log {log}); "
                  "not submitted again (--retry-failed to do so)", file=sys.stderr)
    if retry_failed:
        for c in todo:
            (root / "slurm" / "exit" / c["description"]).unlink(missing_ok=True)
    if todo:
        job = slurm.submit(root, todo, fixed_options(sweep), opts)
        print(f"submitted job array {job}: {len(todo)} case{'s' if len(todo) != 1 else ''} "
              f"({opts.cpus_per_task} cpu{'s' if opts.cpus_per_task != 1 else ''} each)", flush=True)
    print(slurm_status_line(sweep, root), flush=True)
    return 0


def slurm_status_line(sweep: Sweep, root: Path) -> str:
    descs = [c["description"] for c in sweep.cases()]
    st = slurm.case_states(root, descs)
    counts = {k: list(st.values()).count(k) for k in ("done", "running", "pending", "interrupted", "failed", "left")}
    walls = []
    for d in descs:
        p = root / "cases" / d / "summary.json"
        if st[d] == "done" and p.exists():
            s = json.loads(p.read_text())
            walls.append(s["wall_time_rotation"] + s["wall_time_build_and_settle"])
    remaining = counts["running"] + counts["pending"] + counts["interrupted"] + counts["left"]
    slots = max(1, counts["running"])
    eta = f"{sum(walls) / len(walls) * remaining / slots:.0f} s" if walls and remaining else ("0 s" if not remaining else "unknown")
    line = (f"campaign {root} (slurm): {counts['done']} done, {counts['running']} running, {counts['pending']} pending, "
            f"{counts['interrupted']} interrupted, {counts['failed']} failed, {counts['left']} left of {len(descs)}; ETA {eta}")
    for d in descs:
        if st[d] == "failed":
            line += f"\n  failed: {d} (exit {slurm.exit_code(root, d)}; log {slurm.failed_log(root, d)})"
    return line


SUMMARY_COLUMNS = ["case", "cohesion", "baffle_ratio", "baffles", "rpm", "seed", "t_mix_lacey", "t_mix_entropy",
                   "t_mix_lacey_revolutions", "t_half_lacey", "lacey_at_half_cap", "tau_lacey", "tau_entropy",
                   "final_lacey", "final_entropy",
                   "simulated_time", "angle_of_repose", "active_thickness", "active_speed", "fill_fraction",
                   "wall_time", "particle_steps_per_second", "commit"]


def aggregate(sweep: Sweep, root: Path, results: Path) -> list[dict]:
    """results/summary.csv (one row per finished case) and the campaign figures."""
    import csv
    import io

    import numpy as np

    from .mixing import mixing_time
    rows = []
    for c in sweep.cases():
        d = root / "cases" / c["description"]
        if case_status(d) != "done":
            continue
        s = json.loads((d / "summary.json").read_text())
        ts = read_rows(d / "timeseries.csv")
        fit = lambda n: (s.get(f"fit_{n}") or {}).get("tau")  # noqa: E731
        t, lacey = [float(r["time"]) for r in ts], [float(r["lacey"]) for r in ts]
        # Rate measures that need no fit and no final mixing: runs capped before Lacey reaches
        # the threshold still rank by how soon they are half mixed and how far they got halfway.
        t_half = mixing_time(t, lacey, 0.5)
        at_half_cap = float(np.interp(0.5 * sweep.max_time, t, lacey)) if t and t[-1] >= 0.5 * sweep.max_time else None
        rows.append(dict(case=c["description"], cohesion=c["cohesion"], baffle_ratio=c["baffle_ratio"], baffles=c["baffles"],
                         rpm=c["rpm"], seed=c["seed"], t_mix_lacey=s["t_mix_lacey"], t_mix_entropy=s["t_mix_entropy"],
                         t_mix_lacey_revolutions=s["t_mix_lacey_revolutions"], t_half_lacey=t_half,
                         lacey_at_half_cap=at_half_cap, tau_lacey=fit("lacey"),
                         tau_entropy=fit("entropy"), final_lacey=s["final_lacey"], final_entropy=s["final_entropy"],
                         simulated_time=float(ts[-1]["time"]), angle_of_repose=s.get("angle_of_repose_mean_last_2s"),
                         active_thickness=s.get("active_thickness_mean_last_2s"),
                         active_speed=s.get("active_speed_mean_last_2s"), fill_fraction=s["fill_fraction"],
                         wall_time=s["wall_time_rotation"] + s["wall_time_build_and_settle"],
                         particle_steps_per_second=s["particle_steps_per_second"], commit=s["commit"]))
    results.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, SUMMARY_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    atomic_write_bytes(results / "summary.csv", buf.getvalue().encode())
    atomic_write_json(results / "summary.provenance.json", dict(provenance(sys.argv), campaign=str(root),
                                                                 sweep=sweep.__dict__, cases=len(rows)))
    if rows:
        figures(sweep, root, results, rows)
    return rows


def figures(sweep: Sweep, root: Path, results: Path, rows: list[dict]) -> None:
    import numpy as np
    from . import plots
    plt = plots.pyplot()
    # t_R against L_b/R per cohesion; error bars over repeats; "not reached" drawn at the cap
    fig, ax = plt.subplots(figsize=(6, 4))
    for k in sweep.cohesion:
        xs, ys, es, capped = [], [], [], []
        for r in sweep.baffle_ratio:
            vals = [row["t_mix_lacey"] for row in rows if row["cohesion"] == k and row["baffle_ratio"] == r]
            if not vals:
                continue
            reached = [v for v in vals if v is not None]
            if reached:
                xs.append(r)
                ys.append(np.mean(reached))
                es.append(np.std(reached) if len(reached) > 1 else 0.0)
            if len(reached) < len(vals):
                capped.append(r)
        line = ax.errorbar(xs, ys, yerr=es, marker="o", capsize=3, label=f"k = {k:g} J/m$^3$")
        if capped:
            ax.scatter(capped, [sweep.max_time] * len(capped), marker="^", color=line[0].get_color())
    ax.set_xlabel("baffle length $L_b/R$ [-]")
    ax.set_ylabel("mixing time $t_R$ (Lacey $\\geq$ %g) [s]" % sweep.threshold)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="triangles: not mixed by the time cap", title_fontsize=7)
    plots.save(fig, results / "t_mix_vs_baffle_length.png")
    # M(t) curves per cohesion
    fig, axes = plt.subplots(1, len(sweep.cohesion), figsize=(4 * len(sweep.cohesion), 3.5), squeeze=False, sharey=True)
    for ax, k in zip(axes[0], sweep.cohesion):
        for row in rows:
            if row["cohesion"] != k:
                continue
            ts = read_rows(root / "cases" / row["case"] / "timeseries.csv")
            ax.plot([float(r["time"]) for r in ts], [float(r["lacey"]) for r in ts], label=f"$L_b/R$={row['baffle_ratio']:g}")
        ax.axhline(sweep.threshold, color="0.5", ls="--", lw=1)
        ax.set_title(f"k = {k:g} J/m$^3$")
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("Lacey index M [-]")
    axes[0][-1].legend(fontsize=7)
    plots.save(fig, results / "mixing_curves.png")
    # grid of final transverse snapshots
    nr, nc = len(sweep.cohesion), len(sweep.baffle_ratio)
    fig, axes = plt.subplots(nr, nc, figsize=(2.2 * nc, 2.2 * nr), squeeze=False)
    for i, k in enumerate(sweep.cohesion):
        for j, r in enumerate(sweep.baffle_ratio):
            ax = axes[i][j]
            ax.set_axis_off()
            row = next((x for x in rows if x["cohesion"] == k and x["baffle_ratio"] == r and x["seed"] == 1), None)
            states = sorted((root / "cases" / row["case"] / "states").glob("*.npz")) if row else []
            if not states:
                continue
            d = np.load(states[-1])
            ax.scatter(d["x"], d["z"], s=0.3, c=np.where(d["color"] == 1, "gold", "k"))
            t = np.linspace(0, 2 * math.pi, 200)
            R = json.loads((root / "cases" / row["case"] / "params.json").read_text())["preset"]["drum_radius"]
            ax.plot(R * np.cos(t), R * np.sin(t), color="0.4", lw=0.8)
            ax.set_aspect("equal")
            ax.set_title(f"k={k:g}, $L_b/R$={r:g}\nt={float(d['time']):.1f} s", fontsize=6)
    plots.save(fig, results / "final_snapshots.png")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="drummix campaign", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run (or resume) a campaign")
    r.add_argument("sweep", nargs="?", default=None, help="sweep file (TOML); default: the paper's sweep")
    r.add_argument("--dir", required=True, type=Path, help="campaign folder (cases, logs, table)")
    r.add_argument("-j", "--jobs", type=int, default=1, help="simultaneous YADE jobs (yade-batch -j; local backend)")
    r.add_argument("--job-threads", type=int, default=1, help="OpenMP threads of each job (SLURM: --cpus-per-task; default 1)")
    r.add_argument("--poll", type=float, default=30.0, help="seconds between progress lines (local backend)")
    r.add_argument("--backend", choices=("local", "slurm"), default="local",
                   help="local: yade-batch on this machine, until done (default); slurm: submit a job array and return")
    r.add_argument("--partition", default=None, help="SLURM partition (default: the cluster's)")
    r.add_argument("--account", default=None, help="SLURM account (default: the user's)")
    r.add_argument("--time-limit", default=None, help="SLURM time limit of each case, as sbatch --time (e.g. 02:00:00)")
    r.add_argument("--sbatch-option", action="append", default=[], metavar="OPT",
                   help="further sbatch option, verbatim (repeatable), e.g. --sbatch-option=--qos=short")
    r.add_argument("--retry-failed", action="store_true", help="SLURM: submit cases whose task failed again")
    s = sub.add_parser("status", help="done / running / left")
    s.add_argument("sweep", nargs="?", default=None)
    s.add_argument("--dir", required=True, type=Path)
    a = sub.add_parser("aggregate", help="results/summary.csv and figures")
    a.add_argument("sweep", nargs="?", default=None)
    a.add_argument("--dir", required=True, type=Path)
    a.add_argument("--results", type=Path, default=REPO / "results")
    args = ap.parse_args(argv)
    try:
        sweep = load_sweep(args.sweep)
    except ParameterError as exc:
        ap.exit(2, f"error: {exc}\n")
    if args.cmd == "run":
        if args.jobs < 1 or args.job_threads < 1:
            ap.exit(2, f"error: --jobs {args.jobs} --job-threads {args.job_threads} (allowed: >= 1 each)\n")
        if args.backend == "local":
            return run(sweep, args.dir, args.jobs, args.poll, args.job_threads)
        opts = slurm.SlurmOptions(args.partition, args.account, args.time_limit, args.job_threads, tuple(args.sbatch_option))
        try:
            return run_slurm(sweep, args.dir, opts, args.retry_failed)
        except ParameterError as exc:
            ap.exit(2, f"error: {exc}\n")
    if args.cmd == "status":
        uses_slurm = (args.dir / "slurm" / "submissions.json").exists()
        print(slurm_status_line(sweep, args.dir) if uses_slurm else status_line(sweep, args.dir, time.time(), 0))
        return 0
    rows = aggregate(sweep, args.dir, args.results)
    print(f"{args.results}/summary.csv: {len(rows)} cases")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
