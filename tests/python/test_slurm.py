"""The SLURM backend against a real one-node SLURM (munged, slurmctld, slurmd on localhost):
a two-case micro-campaign submitted, one task cancelled mid-run and resumed from its checkpoint,
the summary identical to a local run of the same sweep; a bad partition refused with SLURM's
own message."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from slurm_cluster import LocalSlurm, missing
from test_campaign import aggregated, micro_sweep, run_uninterrupted

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(bool(missing()) or os.geteuid() != 0,
                                reason=f"SLURM test needs root and Debian's {', '.join(missing()) or 'packages'} "
                                       "(scripts/test.sh installs slurmctld slurmd slurm-client munge)")


def drummix(cluster: LocalSlurm, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "drummix.campaign", *args], cwd=REPO, capture_output=True, text=True,
                          env=dict(cluster.env, PYTHONPATH=str(REPO / "scripts"), OMP_NUM_THREADS="1"), timeout=timeout)


def wait(what, predicate, timeout: float = 600, every: float = 0.5):
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out waiting for {what}")


def status(cluster: LocalSlurm, sweep: Path, root: Path) -> str:
    p = drummix(cluster, "status", str(sweep), "--dir", str(root))
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def test_slurm_campaign_cancel_resume_equals_local(tmp_path):
    sweep = micro_sweep(tmp_path)
    run_uninterrupted(sweep, tmp_path / "local")  # the same sweep run locally, uninterrupted
    root = tmp_path / "cluster"
    with LocalSlurm(tmp_path / "slurm") as cluster:
        p = drummix(cluster, "run", str(sweep), "--dir", str(root), "--backend", "slurm", "--job-threads", "1",
                    "--time-limit", "00:30:00")
        assert p.returncode == 0, p.stdout + p.stderr
        assert "submitted job array" in p.stdout and "2 case" in p.stdout
        job = json.loads((root / "slurm" / "submissions.json").read_text())[0]["job"]
        # cancel the first task that has written a checkpoint, while it runs
        cases = json.loads((root / "slurm" / "submissions.json").read_text())[0]["cases"]
        victim = wait("a checkpoint", lambda: next((c for c in cases if (root / "cases" / c / "checkpoint.json").exists()
                                                    and not (root / "cases" / c / "summary.json").exists()), None), every=0.1)
        cluster.run("scancel", f"{job}_{cases.index(victim)}")
        wait("the cancelled task to leave the queue", lambda: f"{victim}" not in _queued(cluster, root))
        assert not (root / "cases" / victim / "summary.json").exists()  # it really was cut short
        wait("the other task", lambda: (lambda n: n["running"] == n["pending"] == 0)(counts(status(cluster, sweep, root))))
        n = counts(status(cluster, sweep, root))
        assert n["interrupted"] == 1 and n["done"] == 1, n
        # run again: only the interrupted case is submitted, and it continues from its checkpoint
        p = drummix(cluster, "run", str(sweep), "--dir", str(root), "--backend", "slurm")
        assert p.returncode == 0, p.stdout + p.stderr
        assert "1 case" in p.stdout
        wait("both cases done", lambda: counts(status(cluster, sweep, root))["done"] == 2)
        log = (root / "logs").glob("slurm-*.out")
        assert any("resum" in f.read_text().lower() for f in log), "the resubmitted task did not resume a checkpoint"
        # a further run submits nothing
        p = drummix(cluster, "run", str(sweep), "--dir", str(root), "--backend", "slurm")
        assert p.returncode == 0 and "submitted" not in p.stdout, p.stdout
        # a bad partition: refused with SLURM's message, before anything runs
        p = drummix(cluster, "run", str(sweep), "--dir", str(tmp_path / "bad"), "--backend", "slurm", "--partition", "nosuch")
        assert p.returncode == 2 and "Invalid partition name specified" in p.stderr, p.stdout + p.stderr
    a = aggregated(sweep, tmp_path / "local", tmp_path / "results-local")
    b = aggregated(sweep, tmp_path / "cluster", tmp_path / "results-cluster")
    assert len(a) == 2 and a == b


def counts(line: str) -> dict[str, int]:
    """The numbers of `campaign status`'s first line, by the word after each."""
    words = line.split("\n")[0].replace(",", " ").replace(";", " ").split()
    return {w: int(n) for n, w in zip(words, words[1:]) if n.isdigit()}


def _queued(cluster: LocalSlurm, root: Path) -> str:
    subs = json.loads((root / "slurm" / "submissions.json").read_text())
    out = cluster.run("squeue", "-h", "-r", "-j", ",".join(s["job"] for s in subs), "-o", "%F %K %T", check=False).stdout
    names = []
    for row in out.splitlines():
        job, index, _ = row.split()
        for s in subs:
            if s["job"] == job:
                names.append(s["cases"][int(index)])
    return " ".join(names)
