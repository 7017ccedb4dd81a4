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
    [slurm]                             # defaults for --backend slurm: partition, account,
                                        # time_limit ("04:00:00"), sbatch_options = ["--qos=low"]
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
from .processes import campaign_jobs, deferred, folder_lock, stop_jobs, stopped_by_signals
from .presets import ParameterError, check_range
from .recorder import atomic_write_bytes, atomic_write_json, provenance, ran_at, read_rows, replace_section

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
    # [slurm] partition, account, time_limit, sbatch_options: defaults of campaign run's flags
    # for the SLURM backend (not part of the sweep's identity: they change where it runs, not what)
    slurm: dict = field(default_factory=dict)

    def validate(self) -> None:
        from .main import option_actions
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
        # Swept or set by the sweep's own keys (duration = max_time, ...), or resume semantics.
        reserved = {"help", "out", "cohesion", "baffles", "baffle_ratio", "rpm", "seed", "duration", "stop_when_mixed",
                    "threshold", "checkpoint_interval", "quiet", "resume"}
        known = set(option_actions())
        for k in self.options:
            check_range(f"options.{k}", k, k in known - reserved,
                        "a run_drum.py option other than those the sweep sets itself: " + ", ".join(sorted(known - reserved)))

    def cases(self) -> list[dict[str, Any]]:
        """One dict per job; L_b/R = 0 appears once per cohesion and rpm (no baffles). Seeds come
        outermost: a study run in pieces has every case once before it has any twice."""
        out, seen = [], set()
        for s, k, r, n, w in itertools.product(range(1, self.repeats + 1), self.cohesion, self.baffle_ratio,
                                               self.baffle_count, self.rpm):
            n = 0 if r == 0 else n
            name = f"k{k:g}_lb{r:.3f}_nb{n}_rpm{w:g}_s{s}"
            if name in seen:
                continue
            seen.add(name)
            out.append(dict(description=name, cohesion=k, baffle_ratio=r, baffles=n, rpm=w, seed=s))
        return out


def sweep_from_dict(d: dict) -> Sweep:
    """The Sweep a campaign folder's sweep.json recorded."""
    kw = {k: tuple(v) if k in LIST_KEYS else v for k, v in d.items()}
    return Sweep(**kw)



def sweep_difference(old: Sweep, new: Sweep) -> list[str]:
    """The settings in which two sweeps differ, as 'key: old -> new'."""
    a, b = json.loads(json.dumps(old.__dict__)), json.loads(json.dumps(new.__dict__))
    out = []
    for k in sorted((set(a) | set(b)) - {"slurm"}):
        if k == "options":
            for o in sorted(set(a.get(k, {})) | set(b.get(k, {}))):
                if a.get(k, {}).get(o) != b.get(k, {}).get(o):
                    out.append(f"options.{o}: {a.get(k, {}).get(o)!r} -> {b.get(k, {}).get(o)!r}")
        elif a.get(k) != b.get(k):
            out.append(f"{k}: {a.get(k)!r} -> {b.get(k)!r}")
    return out


def folder_sweep(root: Path, given: Sweep | None) -> Sweep:
    """The sweep a campaign folder was run with; a given one must be the same (refused, with the
    difference named, otherwise). Without either: the paper's default sweep."""
    saved = root / "sweep.json"
    if not saved.exists():
        return given if given is not None else Sweep()
    old = sweep_from_dict(json.loads(saved.read_text())["sweep"])
    if given is not None:
        diff = sweep_difference(old, given)
        if diff:
            raise ParameterError(f"campaign folder {root} holds a different sweep ({'; '.join(diff)}): "
                                 "use another --dir, or the sweep it was run with")
    return old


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
        elif key == "slurm" and isinstance(value, dict):
            for k2, v2 in value.items():
                ok = (k2 in ("partition", "account", "time_limit") and isinstance(v2, str)) or (
                    k2 == "sbatch_options" and isinstance(v2, list) and all(isinstance(x, str) for x in v2))
                if not ok:
                    raise ParameterError(f"sweep file {path}: slurm.{k2}={v2!r} (allowed: partition, account, time_limit "
                                         "as strings; sbatch_options as a list of strings)")
            kw[key] = dict(value)
        else:
            allowed = ", ".join(sorted([*LIST_KEYS, *SCALAR_KEYS, "options", "slurm"]))
            raise ParameterError(f"sweep file {path}: unknown key {key!r} (allowed: {allowed})")
    sweep = Sweep(**kw)
    sweep.validate()
    return sweep


# run_drum.py options that do not change a case's physics or results.
IDENTITY_IGNORED = {"out", "quiet", "resume", "timing"}


def expected_parameters(sweep: Sweep, case: dict) -> dict[str, Any]:
    """Every run_drum.py option's value for a case of the sweep (argparse dests)."""
    from .main import option_actions
    values = {d: a.default for d, a in option_actions().items()}
    values.update(fixed_options(sweep))
    values.update(cohesion=case["cohesion"], baffle_ratio=case["baffle_ratio"], baffles=case["baffles"], rpm=case["rpm"],
                  seed=case["seed"])
    return values


def identity_difference(case_dir: Path, expected: dict[str, Any]) -> list[str]:
    """Options with which the run in case_dir differs from what the sweep asks ('key: ran -> asked')."""
    try:
        ran = json.loads((case_dir / "params.json").read_text())["parameters"]
    except (OSError, KeyError, ValueError):
        return ["params.json: unreadable"]
    from .main import option_actions
    defaults = {d: a.default for d, a in option_actions().items()}
    out = []
    for k, v in expected.items():
        if k in IDENTITY_IGNORED:
            continue
        r = ran.get(k, defaults.get(k))  # an option newer than the run: it ran with its default
        same = (r == v) or (isinstance(r, (int, float)) and isinstance(v, (int, float)) and float(r) == float(v))
        if not same:
            out.append(f"{k}: {r!r} -> {v!r}")
    return out


def case_status(case_dir: Path, expected: dict[str, Any] | None = None) -> str:
    """done / started / left; with expected parameters, a finished or started run made with
    other options is refused, naming them (a case never silently reuses another's run)."""
    state = "done" if (case_dir / "summary.json").exists() else "started" if (case_dir / "params.json").exists() else "left"
    if state != "left" and expected is not None:
        diff = identity_difference(case_dir, expected)
        if diff:
            raise ParameterError(f"{case_dir} was run with other options than the sweep asks ({'; '.join(diff)}): "
                                 "remove it or use another --dir")
    return state


LIGHT_FILES = ("params.json", "timeseries.csv", "summary.json", "final_snapshot.png", "final_state.npz")


def finished_case(sweep: Sweep, root: Path, case: dict, published: Path | None) -> Path | None:
    """Where a case's finished run is: its campaign folder, else the published (committed)
    results; None if neither holds it. Both are checked against the sweep's options."""
    expected = expected_parameters(sweep, case)
    d = root / "cases" / case["description"]
    if case_status(d, expected) == "done":
        return d
    if published is not None:
        p = published / "cases" / case["description"]
        if all((p / f).exists() for f in ("params.json", "summary.json", "timeseries.csv")) and case_status(p, expected) == "done":
            return p
    return None


def publish(sweep: Sweep, root: Path, dest: Path, git_commit: bool = False, keep_going: bool = False) -> list[str]:
    """Copy each finished case's light results (LIGHT_FILES: kilobytes) to dest/cases/<case>/;
    with git_commit, commit each new case on its own (only those paths). Returns the new cases.
    keep_going: a case that fails is reported and skipped (tried again at the next call)."""
    new = []
    for c in sweep.cases():
        try:
            if _publish_case(sweep, root, dest, c, git_commit):
                new.append(c["description"])
        except Exception as e:  # noqa: BLE001 (keep_going: any failure of one case)
            if not keep_going:
                raise
            print(f"warning: {c['description']} not published ({e}); tried again at the next poll", file=sys.stderr, flush=True)
    return new


def _publish_case(sweep: Sweep, root: Path, dest: Path, c: dict, git_commit: bool) -> bool:
    """publish() of one case; whether it is new (copied, or committed with git_commit)."""
    import shutil
    src = root / "cases" / c["description"]
    if case_status(src, expected_parameters(sweep, c)) != "done":
        return False
    out = dest / "cases" / c["description"]
    copied = (out / "summary.json").exists() and (out / "summary.json").read_bytes() == (src / "summary.json").read_bytes()
    if not copied:
        _COMMITTED.discard(out.resolve())  # a new copy is not committed until it is
        out.mkdir(parents=True, exist_ok=True)
        # summary.json last: a copy cut short is not taken for a finished one.
        for f in [x for x in LIGHT_FILES if x != "summary.json"] + ["summary.json"]:
            if (src / f).exists():
                tmp = out / f".{f}.tmp"
                shutil.copyfile(src / f, tmp)
                tmp.replace(out / f)
    # (also a copy whose commit failed before; once seen committed, git is not asked again:
    # a running campaign publishes at every poll)
    needs_commit = git_commit and not (copied and out.resolve() in _COMMITTED) and not _committed(out)
    if git_commit and not needs_commit:
        _COMMITTED.add(out.resolve())
    if not needs_commit:
        return not git_commit and not copied
    commit = ", resumed at ".join(x[:7] for x in ran_at(json.loads((src / "summary.json").read_text())))
    commit_path(out, f"study: case {c['description']} (run at {commit})")
    _COMMITTED.add(out.resolve())
    return True


def commit_path(path: Path, message: str) -> None:
    """git add and commit exactly `path` (a folder of published results) in the repository that
    holds it (this clone for results/...), waiting for another git's index lock; ParameterError
    naming the command if git fails or path is outside a repository."""
    top = subprocess.run(["git", "-C", str(path), "rev-parse", "--show-toplevel"], capture_output=True, text=True)
    if top.returncode != 0:
        raise ParameterError(f"--git-commit: {path} is not inside a git repository")
    git = ["git", "-C", top.stdout.strip()]
    for cmd in ([*git, "add", "--", str(path.resolve())], [*git, "commit", "-q", "-m", message, "--", str(path.resolve())]):
        proc = _git_waiting_for_lock(cmd)
        if proc.returncode != 0:
            raise ParameterError(f"publishing {path.name}: {' '.join(cmd[3:5])} failed: {(proc.stderr or proc.stdout).strip()}")


def _git_waiting_for_lock(cmd: list[str], wait: float = 60.0) -> subprocess.CompletedProcess:
    """Run a git command; while another git holds the repository's index lock (a user committing
    in the clone the study publishes to), try again for up to `wait` seconds."""
    t_end = time.time() + wait
    while True:
        with deferred():
            proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode == 0 or "index.lock" not in proc.stderr or time.time() > t_end:
            return proc
        time.sleep(0.5)


_COMMITTED: set[Path] = set()  # published case folders seen committed by this process


def _committed(path: Path) -> bool:
    """Every file under path is committed and unchanged (and there is at least one)."""
    top = subprocess.run(["git", "-C", str(path), "rev-parse", "--show-toplevel"], capture_output=True, text=True)
    if top.returncode != 0:
        return False
    git = ["git", "-C", top.stdout.strip()]
    tracked = subprocess.run([*git, "ls-files", "--", str(path.resolve())], capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run([*git, "status", "--porcelain", "--", str(path.resolve())], capture_output=True, text=True).stdout.strip()
    return bool(tracked) and not dirty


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


def status_line(sweep: Sweep, root: Path, published: Path | None = None, jobs: int | None = None) -> str:
    """One line of progress. ETA: the finished cases' recorded wall times (each a whole run's,
    across its resumptions), `jobs` (or the started cases) at a time. Not the driver's own pace:
    a driver that resumes cases near their end would extrapolate from minutes to hours."""
    where = case_states(sweep, root, published)
    st = [v if isinstance(v, str) else "done" for v in where.values()]
    done, started = st.count("done"), st.count("started")
    left = len(st) - done - started
    eta = eta_text(case_walls([d for d in where.values() if isinstance(d, Path)]), len(st) - done, jobs or max(1, started))
    return f"campaign {root}: {done} done, {started} running or interrupted, {left} left of {len(st)}; ETA {eta}"


def case_states(sweep: Sweep, root: Path, published: Path | None = None) -> dict[str, Path | str]:
    """Per case (by description, in sweep order): the folder of its finished run, else
    "started" or "left"."""
    out: dict[str, Path | str] = {}
    for c in sweep.cases():
        d = finished_case(sweep, root, c, published)
        out[c["description"]] = d if d is not None else case_status(root / "cases" / c["description"])
    return out


def started_lines(sweep: Sweep, root: Path, published: Path | None = None) -> list[str]:
    """A line per started, unfinished case: how far its run got (its time series' last row)."""
    out = []
    for name, state in case_states(sweep, root, published).items():
        if state != "started":
            continue
        d = root / "cases" / name
        try:
            last = read_rows(d / "timeseries.csv")[-1]
            where = f"t = {float(last['time']):.1f} s of at most {sweep.max_time:g} s, Lacey {float(last['lacey']):.2f}"
        except (OSError, IndexError, KeyError, ValueError):
            where = "no record yet"
        out.append(f"  {name}: {where}")
    return out


def case_walls(folders: list[Path]) -> list[float]:
    """Wall time [s] (build, settle and rotation) of each finished case folder that recorded it."""
    walls = []
    for d in folders:
        try:
            s = json.loads((d / "summary.json").read_text())
            walls.append(float(s["wall_time_rotation"]) + float(s["wall_time_build_and_settle"]))
        except (OSError, KeyError, TypeError, ValueError):
            pass
    return walls


def duration_text(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 2 * 3600:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def eta_text(walls: list[float], remaining: int, slots: int) -> str:
    """Remaining cases at the finished ones' mean wall time, `slots` at a time, and how."""
    if remaining == 0:
        return "0 s"
    if not walls:
        return "unknown"
    mean = sum(walls) / len(walls)
    return f"{duration_text(mean * remaining / max(1, slots))} ({remaining} cases x {duration_text(mean)}, {max(1, slots)} at a time)"


def start(sweep: Sweep, root: Path) -> None:
    """Record the sweep in a new campaign folder; an existing folder must hold the same one."""
    folder_sweep(root, sweep)
    root.mkdir(parents=True, exist_ok=True)
    if not (root / "sweep.json").exists():
        atomic_write_json(root / "sweep.json", dict(provenance(sys.argv), sweep=sweep.__dict__))


def run(sweep: Sweep, root: Path, jobs: int, poll: float = 30.0, job_threads: int = 1, published: Path | None = None,
        git_commit: bool = False) -> int:
    """Run every unfinished case through bin/yade-batch; finished ones (here or in the published
    results) are skipped, interrupted ones continue from their checkpoints. With published, each
    case's light results go there as it finishes (and are committed with git_commit)."""
    start(sweep, root)
    todo = [c for c in sweep.cases() if finished_case(sweep, root, c, published) is None]
    for c in todo:  # a started run with other options is refused before anything runs
        case_status(root / "cases" / c["description"], expected_parameters(sweep, c))
    print(status_line(sweep, root, published, jobs), flush=True)
    if published is not None:  # (a case that cannot be published now does not keep the others from running)
        publish(sweep, root, published, git_commit, keep_going=True)
    if not todo:
        return 0
    table = write_table(sweep, todo, root)
    cmd = [str(REPO / "bin" / "yade-batch"), "-j", str(jobs), "--job-threads", str(job_threads), "--disable-pynotify",
           "--log", str(root / "logs" / "@.log"), str(table), str(REPO / "scripts" / "run_drum.py")]
    (root / "logs").mkdir(exist_ok=True)
    with open(root / "logs" / "yade-batch.out", "ab") as log, folder_lock(root), stopped_by_signals() as signals:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=root, stdin=subprocess.DEVNULL)
        try:
            while proc.poll() is None:
                time.sleep(poll)
                if published is not None:
                    for d in publish(sweep, root, published, git_commit, keep_going=True):
                        print(f"published {d} to {published}", flush=True)
                print(status_line(sweep, root, published, jobs), flush=True)
        finally:
            signals.hold()
            if proc.poll() is None or campaign_jobs(root):  # this driver failed or was stopped: its jobs too
                stop_jobs(proc, root)
    if published is not None:
        for d in publish(sweep, root, published, git_commit, keep_going=True):
            print(f"published {d} to {published}", flush=True)
    print(status_line(sweep, root, published, jobs), flush=True)
    failed = [c["description"] for c in todo if finished_case(sweep, root, c, published) is None]
    if failed:
        print(f"not finished: {', '.join(failed)} (logs in {root / 'logs'}; run again to resume)", file=sys.stderr)
        return 1
    return 0


def published_done(sweep: Sweep, root: Path, published: Path | None) -> set[str]:
    return {c["description"] for c in sweep.cases() if published is not None and finished_case(sweep, root, c, published)}


def run_slurm(sweep: Sweep, root: Path, opts: slurm.SlurmOptions, retry_failed: bool = False,
              published: Path | None = None) -> int:
    """Submit the unfinished cases as one SLURM job array and return (the cluster runs them).
    Cases queued or running already, finished ones and (unless retry_failed) failed ones are
    not submitted; interrupted ones continue from their checkpoints."""
    opts.validate()
    start(sweep, root)
    cases = sweep.cases()
    for c in cases:
        case_status(root / "cases" / c["description"], expected_parameters(sweep, c))
    states = slurm.case_states(root, [c["description"] for c in cases], published_done(sweep, root, published))
    skip = {"done", "running", "pending"} | (set() if retry_failed else {"failed"})
    todo = [c for c in cases if states[c["description"]] not in skip]
    for c in cases:
        if states[c["description"]] == "failed" and not retry_failed:
            log = slurm.failed_log(root, c["description"])
            print(f"failed: {c['description']} (exit {slurm.exit_code(root, c['description'])}; log {log}); "
                  "not submitted again (--retry-failed to do so)", file=sys.stderr)
    if todo:
        job = slurm.submit(root, todo, fixed_options(sweep), opts)
        for c in todo:  # their old exit codes belong to tasks before this submission
            (root / "slurm" / "exit" / c["description"]).unlink(missing_ok=True)
        print(f"submitted job array {job}: {len(todo)} case{'s' if len(todo) != 1 else ''} "
              f"({opts.cpus_per_task} cpu{'s' if opts.cpus_per_task != 1 else ''} each)", flush=True)
    print(slurm_status_line(sweep, root, published), flush=True)
    return 0


def slurm_status_line(sweep: Sweep, root: Path, published: Path | None = None) -> str:
    descs = [c["description"] for c in sweep.cases()]
    st = slurm.case_states(root, descs, published_done(sweep, root, published))
    counts = {k: list(st.values()).count(k) for k in ("done", "running", "pending", "interrupted", "failed", "left")}
    # (published cases: their wall time is not this campaign's)
    walls = case_walls([root / "cases" / d for d in descs if st[d] == "done"])
    remaining = counts["running"] + counts["pending"] + counts["interrupted"] + counts["left"]
    eta = eta_text(walls, remaining, max(1, counts["running"]))
    line = (f"campaign {root} (slurm): {counts['done']} done, {counts['running']} running, {counts['pending']} pending, "
            f"{counts['interrupted']} interrupted, {counts['failed']} failed, {counts['left']} left of {len(descs)}; ETA {eta}")
    for d in descs:
        if st[d] == "failed":
            line += f"\n  failed: {d} (exit {slurm.exit_code(root, d)}; log {slurm.failed_log(root, d)})"
    return line


SUMMARY_COLUMNS = ["case", "cohesion", "baffle_ratio", "baffles", "rpm", "seed", "t_mix_lacey", "t_mix_entropy",
                   "t_mix_lacey_revolutions", "t_half_lacey", "lacey_at_half_cap", "lacey_at_5s", "lacey_at_10s",
                   "tau_lacey", "tau_entropy", "final_lacey", "final_entropy",
                   "simulated_time", "angle_of_repose", "active_thickness", "active_speed", "fill_fraction",
                   "wall_time", "particle_steps_per_second", "commit"]
FIXED_TIMES = (5.0, 10.0)  # s: the Lacey index at these times, a fit-free rate for every run


def tracked_by_git(path: Path) -> bool:
    path = Path(path).resolve()
    proc = subprocess.run(["git", "-C", str(path.parent), "ls-files", "--error-unmatch", str(path)], capture_output=True)
    return proc.returncode == 0


def record_resolution(sweep: Sweep) -> float:
    """The runs' record interval [s]: t_R and t(M = 0.5) are record times, read to it."""
    from .main import option_actions
    return float(sweep.options.get("record_interval", option_actions()["record_interval"].default))


def aggregate(sweep: Sweep, root: Path, results: Path, published: Path | None = None, overwrite: bool = False,
              report: Path | None = None) -> list[dict]:
    """results/summary.csv (one row per finished run), claims.md / claims.json (C1-C4 with
    intervals over seeds) and the campaign figures. Runs come from the campaign folder or the
    published results. Committed results are not replaced by different ones unless overwrite.
    report: a hand-written report whose marked section ``campaign-aggregate`` gets the tables
    of t_R per packing and per case, the verdicts and the cost (recorder.replace_section)."""
    import csv
    import io

    import numpy as np

    from . import claims
    from .mixing import mixing_time
    # The tree as it was before this call wrote anything (its own outputs would make it dirty).
    tree = provenance(sys.argv)
    rows, where, ran = [], {}, set()
    for c in sweep.cases():
        d = finished_case(sweep, root, c, published)
        if d is None:
            continue
        where[c["description"]] = d
        s = json.loads((d / "summary.json").read_text())
        ran.update(ran_at(s))  # a resumed run: every commit it ran at
        ts = read_rows(d / "timeseries.csv")
        fit = lambda n: (s.get(f"fit_{n}") or {}).get("tau")  # noqa: E731
        t, lacey = [float(r["time"]) for r in ts], [float(r["lacey"]) for r in ts]
        # Rate measures that need no fit and no final mixing: runs capped before Lacey reaches
        # the threshold still rank by how soon they are half mixed and how far they got.
        t_half = mixing_time(t, lacey, 0.5)
        # A run stopped because it stayed mixed keeps its last value (it held above the
        # threshold for stop_when_mixed); only runs cut by the cap or unfinished lack later values.
        stopped_mixed = s["t_mix_lacey"] is not None and sweep.stop_when_mixed > 0

        def at(x: float) -> float | None:
            if not t:
                return None
            if t[-1] >= x - 1e-9:
                return float(np.interp(x, t, lacey))
            return float(lacey[-1]) if stopped_mixed else None
        rows.append(dict(case=c["description"], cohesion=c["cohesion"], baffle_ratio=c["baffle_ratio"], baffles=c["baffles"],
                         rpm=c["rpm"], seed=c["seed"], t_mix_lacey=s["t_mix_lacey"], t_mix_entropy=s["t_mix_entropy"],
                         t_mix_lacey_revolutions=s["t_mix_lacey_revolutions"], t_half_lacey=t_half,
                         lacey_at_half_cap=at(0.5 * sweep.max_time), lacey_at_5s=at(5.0), lacey_at_10s=at(10.0),
                         tau_lacey=fit("lacey"), tau_entropy=fit("entropy"), final_lacey=s["final_lacey"],
                         final_entropy=s["final_entropy"], simulated_time=float(ts[-1]["time"]),
                         angle_of_repose=s.get("angle_of_repose_mean_last_2s"),
                         active_thickness=s.get("active_thickness_mean_last_2s"),
                         active_speed=s.get("active_speed_mean_last_2s"), fill_fraction=s["fill_fraction"],
                         wall_time=s["wall_time_rotation"] + s["wall_time_build_and_settle"],
                         particle_steps_per_second=s["particle_steps_per_second"], commit=s["commit"]))
    buf = io.StringIO()
    w = csv.DictWriter(buf, SUMMARY_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    target = results / "summary.csv"
    if (not overwrite and target.exists() and tracked_by_git(target) and target.read_bytes() != buf.getvalue().encode()):
        raise ParameterError(f"{target} is committed and would change: pass --overwrite to replace it, or another --results")
    results.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(target, buf.getvalue().encode())
    # Cases are grouped by (cohesion, L_b/R): only a sweep with one baffle count and one speed
    # has one case per group.
    single = len(sweep.baffle_count) == 1 and len(sweep.rpm) == 1
    resolution = record_resolution(sweep)
    est = claims.case_estimates(rows, sweep.max_time, FIXED_TIMES, resolution) if single else {}
    verdicts = claims.verdicts(est, list(sweep.cohesion), list(sweep.baffle_ratio), sweep.max_time) if single else []
    prov = dict(tree, campaign=str(root), published=str(published) if published else None, sweep=sweep.__dict__,
                runs=len(rows), commits=sorted(ran))
    atomic_write_json(results / "summary.provenance.json", prov)
    finite = lambda x: x if not isinstance(x, float) or math.isfinite(x) else None  # noqa: E731 (JSON has no inf)
    atomic_write_json(results / "claims.json", dict(prov, verdicts=verdicts, estimates={
        f"k={k:g},lb={r:g}": {q: ({a: finite(b) for a, b in v.__dict__.items()} if hasattr(v, "__dict__") else v)
                              for q, v in e.items()} for (k, r), e in est.items()}))
    header = (f"# Claims C1-C4 from {len(rows)} runs\n\nCommand: `{prov['command']}`; runs made at "
              f"{', '.join(c[:7] for c in prov['commits']) or 'no commit'}. Time cap {sweep.max_time:g} s; intervals: "
              f"95 % t-intervals over seeds, the times read to the {resolution:g} s records (a uniform spread over one record "
              "added to each interval's variance); a run not mixed by the cap counts as > cap (drummix.stats).\n\n")
    body = claims.markdown(est, verdicts, rows) if single else ("Not decided: the sweep varies the baffle count or the speed "
                                                          "(the claims compare cohesions and baffle lengths at one of each).\n")
    atomic_write_bytes(results / "claims.md", (header + body).encode())
    if report is not None and not single:
        raise ParameterError(f"--report {report}: the sweep varies the baffle count or the speed; the report's tables "
                             "compare cohesions and baffle lengths at one of each")
    if report is not None:
        how = (f"Aggregated at {prov['commit'][:7]}{' (dirty)' if prov['dirty'] else ''} by `{prov['command']}`; runs made at "
               f"{', '.join(c[:7] for c in prov['commits']) or 'no commit'}; cap {sweep.max_time:g} s.")
        try:
            replace_section(report, "campaign-aggregate",
                            claims.report_section(rows, est, verdicts, sweep.max_time, len(sweep.cases()), how))
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
    if rows and single:
        figures(sweep, where, results, rows, est)
    return rows


def figures(sweep: Sweep, where: dict[str, Path], results: Path, rows: list[dict], est: dict) -> None:
    import numpy as np
    from . import plots
    plt = plots.pyplot()
    # t_R against L_b/R per cohesion: mean and 95 % interval over seeds; censored cases as
    # triangles at the hard lower bound of their mean (the unmixed runs at the cap), never as the cap.
    fig, ax = plt.subplots(figsize=(6, 4))
    for k in sweep.cohesion:
        xs, ys, lo, hi, cens_x, cens_y = [], [], [], [], [], []
        for r in sweep.baffle_ratio:
            e = est.get((float(k), float(r)))
            if e is None:
                continue
            t = e["t_mix"]
            if t.mean is None:
                cens_x.append(r)
                cens_y.append(t.least)
                continue
            xs.append(r)
            ys.append(t.mean)
            bar = t.n >= 2 and np.isfinite(t.high)  # one run has no interval: a bare marker
            lo.append(t.mean - t.low if bar else 0.0)
            hi.append(t.high - t.mean if bar else 0.0)
        if not xs and not cens_x:
            continue  # no run of this cohesion yet (a partial study): no key entry either
        line = ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, label=f"k = {k:g} J/m$^3$")
        if cens_x:
            ax.scatter(cens_x, cens_y, marker="^", s=60, color=line[0].get_color())
    ax.axhline(sweep.max_time, color="0.6", ls=":", lw=1)
    pad = 0.05 * (max(sweep.baffle_ratio) - min(sweep.baffle_ratio) or 1)
    ax.set_xlim(min(sweep.baffle_ratio) - pad, max(sweep.baffle_ratio) + pad)  # the sweep's range, also when partial
    ax.set_ylim(0, 1.05 * sweep.max_time)
    ax.set_xlabel("baffle length $L_b/R$ [-]")
    ax.set_ylabel("mixing time $t_R$ (Lacey $\\geq$ %g) [s]" % sweep.threshold)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="bars: 95 % over seeds; triangles: not all mixed by the cap (dotted), the mean's lower bound",
              title_fontsize=6)
    plots.save(fig, results / "t_mix_vs_baffle_length.png")
    # M(t): mean over seeds with the band of their range, per case
    fig, axes = plt.subplots(1, len(sweep.cohesion), figsize=(4 * len(sweep.cohesion), 3.5), squeeze=False, sharey=True)
    for ax, k in zip(axes[0], sweep.cohesion):
        for r in sweep.baffle_ratio:
            runs = [x for x in rows if x["cohesion"] == k and x["baffle_ratio"] == r]
            if not runs:
                continue
            series = [read_rows(where[x["case"]] / "timeseries.csv") for x in runs]
            t_end = min(float(s[-1]["time"]) for s in series)
            grid = np.linspace(0, t_end, 200)
            m = np.array([np.interp(grid, [float(q["time"]) for q in s], [float(q["lacey"]) for q in s]) for s in series])
            line, = ax.plot(grid, m.mean(axis=0), label=f"$L_b/R$={r:g} (n={len(runs)})")
            if len(runs) > 1:
                ax.fill_between(grid, m.min(axis=0), m.max(axis=0), color=line.get_color(), alpha=0.2, lw=0)
        plots.mark_if_empty(ax)  # (before the threshold line, which is data too)
        ax.axhline(sweep.threshold, color="0.5", ls="--", lw=1)
        ax.set_title(f"k = {k:g} J/m$^3$")
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("Lacey index M [-]")
    for ax in axes[0]:  # each panel its own key: a partial study has other cases in each
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, title="mean over seeds; band: their range", title_fontsize=6)
    plots.save(fig, results / "mixing_curves.png")
    # final transverse sections of seed 1, baffles drawn, random draw order, colour key
    nr, nc = len(sweep.cohesion), len(sweep.baffle_ratio)
    fig, axes = plt.subplots(nr, nc, figsize=(2.2 * nc, 2.2 * nr), squeeze=False)
    handles = {}
    for i, k in enumerate(sweep.cohesion):
        for j, r in enumerate(sweep.baffle_ratio):
            ax = axes[i][j]
            ax.set_axis_off()
            row = next((x for x in rows if x["cohesion"] == k and x["baffle_ratio"] == r and x["seed"] == min(
                y["seed"] for y in rows if y["cohesion"] == k and y["baffle_ratio"] == r)), None)
            if row is None:
                continue
            d = final_state(where[row["case"]])
            if d is None:
                continue
            params = json.loads((where[row["case"]] / "params.json").read_text())
            R = params["preset"]["drum_radius"]
            handles.update((h.get_label(), h) for h in plots.draw_particles(ax, d["x"], d["z"], d["color"], 0.3))
            n_b = params["preset"]["baffle_count"] if r > 0 else 0
            plots.draw_drum(ax, R, [2 * math.pi * a / n_b for a in range(n_b)], r, -float(d["angle"]))
            ax.set_aspect("equal")
            ax.set_title(f"k={k:g}, $L_b/R$={r:g}\nt={float(d['time']):.1f} s", fontsize=6)
    fig.legend(handles=list(handles.values()), loc="lower center", ncol=2, fontsize=7)
    plots.save(fig, results / "final_snapshots.png")


def final_state(case: Path):
    """The run's final section: final_state.npz, else its last saved state."""
    import numpy as np
    if (case / "final_state.npz").exists():
        return np.load(case / "final_state.npz")
    states = sorted((case / "states").glob("*.npz"))
    return np.load(states[-1]) if states else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="drummix campaign", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sweep_help = "sweep file (TOML); default: the one the campaign folder was run with, else the paper's sweep"
    published_help = "folder of published (committed) light results, e.g. results/study: finished cases there count as done"
    r = sub.add_parser("run", help="run (or resume) a campaign")
    r.add_argument("sweep", nargs="?", default=None, help=sweep_help)
    r.add_argument("--dir", required=True, type=Path, help="campaign folder (cases, logs, table)")
    r.add_argument("-j", "--jobs", type=int, default=1, help="simultaneous YADE threads (yade-batch -j; local backend; default 1)")
    r.add_argument("--job-threads", type=int, default=1, help="OpenMP threads of each job (SLURM: --cpus-per-task; default 1)")
    r.add_argument("--poll", type=float, default=30.0, help="seconds between progress lines (local backend; default 30)")
    r.add_argument("--publish", type=Path, default=None, metavar="DIR",
                   help="copy each finished case's light results to DIR/cases/ as it finishes; " + published_help)
    r.add_argument("--git-commit", action="store_true", help="with --publish: commit each published case on its own")
    r.add_argument("--backend", choices=("local", "slurm"), default="local",
                   help="local: yade-batch on this machine, until done (default); slurm: submit a job array and return")
    r.add_argument("--partition", default=None, help="SLURM partition (default: the cluster's)")
    r.add_argument("--account", default=None, help="SLURM account (default: the user's)")
    r.add_argument("--time-limit", default=None, help="SLURM time limit of each case, as sbatch --time (e.g. 02:00:00)")
    r.add_argument("--sbatch-option", action="append", default=[], metavar="OPT",
                   help="further sbatch option, verbatim (repeatable), e.g. --sbatch-option=--qos=short")
    r.add_argument("--retry-failed", action="store_true", help="SLURM: submit cases whose task failed again")
    s = sub.add_parser("status", help="done / running / left")
    s.add_argument("sweep", nargs="?", default=None, help=sweep_help)
    s.add_argument("--dir", required=True, type=Path)
    s.add_argument("--published", type=Path, default=None, help=published_help)
    p = sub.add_parser("publish", help="copy the finished cases' light results to a folder (and commit them)")
    p.add_argument("sweep", nargs="?", default=None, help=sweep_help)
    p.add_argument("--dir", required=True, type=Path)
    p.add_argument("--to", required=True, type=Path, help="destination, e.g. results/study")
    p.add_argument("--git-commit", action="store_true", help="commit each published case on its own")
    a = sub.add_parser("aggregate", help="summary.csv, claims.md and figures")
    a.add_argument("sweep", nargs="?", default=None, help=sweep_help)
    a.add_argument("--dir", required=True, type=Path)
    a.add_argument("--published", type=Path, default=None, help=published_help)
    a.add_argument("--results", type=Path, default=REPO / "results", help="output folder (default results/)")
    a.add_argument("--overwrite", action="store_true", help="replace a committed summary.csv that would change")
    a.add_argument("--report", type=Path, default=None,
                   help="also rewrite the section between '<!-- campaign-aggregate: begin -->' and '<!-- campaign-aggregate: "
                        "end -->' of this file (e.g. results/REPORT.md) with the tables of t_R, the verdicts and the cost")
    e = sub.add_parser("sensitivity", help="t_R and verdicts recomputed at other cell sizes and thresholds from the "
                                           "runs' saved states (drummix.sensitivity)")
    e.add_argument("sweep", nargs="?", default=None, help=sweep_help)
    e.add_argument("--dir", required=True, type=Path)
    e.add_argument("--cell-size", type=float, action="append", required=True, metavar="M",
                   help="grid cell size [m], repeatable; include the runs' own (0.021 for the paper preset)")
    e.add_argument("--threshold", type=float, action="append", required=True, metavar="X",
                   help="Lacey threshold of t_R [-], repeatable; include the sweep's own")
    e.add_argument("--results", type=Path, required=True, help="output folder, e.g. results/study/sensitivity")
    args = ap.parse_args(argv)
    args.dir = args.dir.resolve()  # yade-batch runs in the folder: every path it is given must be absolute
    try:
        sweep = folder_sweep(args.dir, load_sweep(args.sweep) if args.sweep else None)
        if args.cmd == "run":
            if args.jobs < 1 or args.job_threads < 1:
                raise ParameterError(f"--jobs {args.jobs} --job-threads {args.job_threads} (allowed: >= 1 each)")
            if args.git_commit and args.publish is None:
                raise ParameterError("--git-commit needs --publish DIR")
            if args.backend == "local":
                return run(sweep, args.dir, args.jobs, args.poll, args.job_threads, args.publish, args.git_commit)
            conf = sweep.slurm  # the sweep file's [slurm] table; flags win
            opts = slurm.SlurmOptions(args.partition or conf.get("partition"), args.account or conf.get("account"),
                                      args.time_limit or conf.get("time_limit"), args.job_threads,
                                      tuple(conf.get("sbatch_options", [])) + tuple(args.sbatch_option))
            if args.publish is not None:  # what finished since the last call, then skip what is published
                publish(sweep, args.dir, args.publish, args.git_commit)
            return run_slurm(sweep, args.dir, opts, args.retry_failed, args.publish)
        if args.cmd == "status":
            uses_slurm = (args.dir / "slurm" / "submissions.json").exists()
            print(slurm_status_line(sweep, args.dir, args.published) if uses_slurm
                  else status_line(sweep, args.dir, args.published))
            for line in started_lines(sweep, args.dir, args.published):
                print(line)
            return 0
        if args.cmd == "publish":
            new = publish(sweep, args.dir, args.to, args.git_commit)
            print(f"published {len(new)} case{'s' if len(new) != 1 else ''} to {args.to}")
            return 0
        if args.cmd == "sensitivity":
            from .sensitivity import sensitivity
            rows = sensitivity(sweep, args.dir, args.results, args.cell_size, args.threshold)
            print(f"{args.results}/sensitivity.md: {len(rows)} rows")
            return 0
        rows = aggregate(sweep, args.dir, args.results, args.published, args.overwrite, args.report)
    except ParameterError as exc:
        ap.exit(2, f"error: {exc}\n")
    print(f"{args.results}/summary.csv: {len(rows)} runs; {args.results}/claims.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
