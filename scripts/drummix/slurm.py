"""Campaigns on a SLURM cluster: one job array per submission, one task per unfinished case.

Each task runs ``bin/yade -n -j $SLURM_CPUS_PER_TASK -x scripts/run_drum.py`` for its case into
the case's folder (on the shared filesystem), which checkpoints and resumes as a local run does.
The task records its exit code in ``slurm/exit/<case>`` when it ends by itself; a task the
scheduler kills (time limit, preemption, ``scancel``) writes none, and ``campaign run`` submits
its case again, to continue from the checkpoint (preempted tasks are also requeued by SLURM:
``--requeue``). A case whose task exited with an error is reported with its log and not
submitted again unless asked (``--retry-failed``). Finished cases (``summary.json``) never run
again.

The submissions (job ids and the case of each array index) are kept in ``slurm/submissions.json``
so that ``campaign status`` can read the queue.
"""
from __future__ import annotations

import argparse

import json
import shlex
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .presets import ParameterError
from .recorder import atomic_write_bytes, atomic_write_json

REPO = Path(__file__).resolve().parents[2]
# squeue's states of a task that is still the scheduler's (anything else: it has ended).
QUEUED = {"PENDING", "CONFIGURING", "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED", "RESIZING", "SUSPENDED", "PREEMPTED"}
RUNNING = {"RUNNING", "COMPLETING", "STAGE_OUT", "SIGNALING"}


@dataclass(frozen=True)
class SlurmOptions:
    """What goes to sbatch besides the array itself."""

    partition: str | None = None
    account: str | None = None
    time_limit: str | None = None  # sbatch --time format, e.g. 02:00:00
    cpus_per_task: int = 1  # OpenMP threads of each case
    extra: tuple[str, ...] = field(default_factory=tuple)  # further sbatch options, verbatim

    def validate(self) -> None:
        if self.cpus_per_task < 1:
            raise ParameterError(f"job threads {self.cpus_per_task} (allowed: >= 1)")
        for name in ("partition", "account", "time_limit"):
            v = getattr(self, name)
            if v is not None and (not v or any(c.isspace() for c in v)):
                raise ParameterError(f"slurm {name}={v!r} (allowed: a non-empty word)")

    def sbatch_args(self) -> list[str]:
        a = [f"--cpus-per-task={self.cpus_per_task}"]
        if self.partition:
            a.append(f"--partition={self.partition}")
        if self.account:
            a.append(f"--account={self.account}")
        if self.time_limit:
            a.append(f"--time={self.time_limit}")
        return a + list(self.extra)


def option_flags(values: dict[str, Any]) -> list[str]:
    """run_drum.py's command line for option values keyed by argparse dest."""
    from .main import option_actions
    actions = option_actions()
    out: list[str] = []
    for dest, value in values.items():
        act = actions.get(dest)
        if act is None:
            raise ParameterError(f"option {dest!r} is not a run_drum.py option")
        flag = act.option_strings[-1] if act.option_strings else None
        if act.nargs == 0:  # store_true / store_false
            if bool(value) != bool(act.default):
                out.append(flag)
        elif isinstance(act, argparse._AppendAction):  # repeatable: the flag once a value
            for v in value or []:
                out += [flag, str(v)]
        elif value is not None:
            out += [flag, str(value)]
    return out


def task_script(root: Path, cases: list[dict], fixed: dict[str, Any], opts: SlurmOptions, name: str) -> str:
    """The batch script of one array: task i runs cases[i]."""
    lines = ["#!/bin/bash", f"#SBATCH --job-name={name}", f"#SBATCH --array=0-{len(cases) - 1}",
             f"#SBATCH --output={root}/logs/slurm-%A_%a.out", "#SBATCH --open-mode=append", "#SBATCH --requeue",
             "#SBATCH --ntasks=1", *(f"#SBATCH {a}" for a in opts.sbatch_args()), "set -u"]
    lines.append("case \"$SLURM_ARRAY_TASK_ID\" in")
    for i, c in enumerate(cases):
        out = root / "cases" / c["description"]
        args = option_flags({**fixed, "cohesion": c["cohesion"], "baffle_ratio": c["baffle_ratio"], "baffles": c["baffles"],
                             "rpm": c["rpm"], "seed": c["seed"], "out": str(out)})
        lines.append(f"  {i}) desc={shlex.quote(c['description'])}; args=({' '.join(shlex.quote(a) for a in args)}) ;;")
    lines += ["  *) echo \"no case for array index $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;", "esac",
              f"mkdir -p {shlex.quote(str(root / 'slurm' / 'exit'))}",
              "echo \"drummix: case $desc, job ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID} on $(hostname), restart ${SLURM_RESTART_COUNT:-0}\"",
              f"{shlex.quote(str(REPO / 'bin' / 'yade'))} -n -j \"${{SLURM_CPUS_PER_TASK:-1}}\" -x "
              f"{shlex.quote(str(REPO / 'scripts' / 'run_drum.py'))} \"${{args[@]}}\"",
              "rc=$?",
              # Written only when the run ended by itself: a task killed by the scheduler leaves
              # none, so its case is submitted again and continues from its checkpoint.
              f"tmp={shlex.quote(str(root / 'slurm' / 'exit'))}/.$desc.$$; echo $rc > \"$tmp\" && "
              f"mv \"$tmp\" {shlex.quote(str(root / 'slurm' / 'exit'))}/\"$desc\"",
              "exit $rc"]
    return "\n".join(lines) + "\n"


def sbatch(script: Path) -> str:
    """Submit ``script``; return the job id. SLURM's own message on refusal."""
    proc = subprocess.run(["sbatch", "--parsable", str(script)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise ParameterError(f"sbatch refused the campaign: {proc.stderr.strip() or proc.stdout.strip()}")
    return proc.stdout.strip().split(";")[0]


def submissions(root: Path) -> list[dict]:
    p = root / "slurm" / "submissions.json"
    return json.loads(p.read_text()) if p.exists() else []


def submit(root: Path, cases: list[dict], fixed: dict[str, Any], opts: SlurmOptions) -> str:
    """Write the array script for ``cases`` and submit it; record the submission."""
    opts.validate()
    (root / "slurm").mkdir(parents=True, exist_ok=True)
    (root / "logs").mkdir(exist_ok=True)
    n = len(submissions(root))
    script = root / "slurm" / f"array-{n}.sh"
    atomic_write_bytes(script, task_script(root, cases, fixed, opts, f"drummix-{root.name}").encode())
    job = sbatch(script)
    atomic_write_json(root / "slurm" / "submissions.json",
                      submissions(root) + [dict(job=job, script=script.name, cases=[c["description"] for c in cases])])
    return job


def exit_code(root: Path, desc: str) -> int | None:
    p = root / "slurm" / "exit" / desc
    try:
        return int(p.read_text().strip())
    except (OSError, ValueError):
        return None


def queue(root: Path) -> dict[str, str]:
    """The scheduler's state of each case still in the queue (latest submission wins)."""
    states: dict[str, str] = {}
    subs = submissions(root)
    if not subs:
        return states
    ids = ",".join(s["job"] for s in subs)
    proc = subprocess.run(["squeue", "-h", "-r", "-j", ids, "-o", "%F %K %T"], capture_output=True, text=True)
    if proc.returncode != 0:
        # squeue refuses ids it has forgotten (all ended long ago): nothing is queued then. Any
        # other failure (controller down, timeout) must not make queued cases look interrupted.
        if "Invalid job id" in proc.stderr:
            return states
        raise ParameterError(f"squeue failed, the queue is unknown: {proc.stderr.strip() or proc.stdout.strip()}")
    by_job = {s["job"]: s["cases"] for s in subs}
    for row in proc.stdout.splitlines():
        parts = row.split()
        if len(parts) != 3:
            continue
        job, index, state = parts
        try:
            states[by_job[job][int(index)]] = state
        except (KeyError, ValueError, IndexError):
            continue
    return states


def case_states(root: Path, descriptions: list[str], done: set[str] | frozenset[str] = frozenset()) -> dict[str, str]:
    """done / failed / running / pending / interrupted / left for each case (``done``: cases
    known to be finished elsewhere, e.g. in published results)."""
    q = queue(root)
    out = {}
    for d in descriptions:
        case = root / "cases" / d
        rc = exit_code(root, d)
        if d in done or (case / "summary.json").exists():
            out[d] = "done"
        elif d in q and q[d] in RUNNING:
            out[d] = "running"
        elif d in q and q[d] in QUEUED:
            out[d] = "pending"
        elif rc is not None and 0 < rc < 128:  # >= 128: killed by a signal (the scheduler): interrupted
            out[d] = "failed"
        elif (case / "params.json").exists():
            out[d] = "interrupted"
        else:
            out[d] = "left"
    return out


def failed_log(root: Path, desc: str) -> Path | None:
    """The newest SLURM log of the case's task."""
    for s in reversed(submissions(root)):
        if desc in s["cases"]:
            p = root / "logs" / f"slurm-{s['job']}_{s['cases'].index(desc)}.out"
            return p if p.exists() else None
    return None
