"""Campaign driver: sweep validation, and a two-case micro-campaign run end to end through
yade-batch — generate, run, kill, resume, aggregate — whose resumed summary must equal an
uninterrupted one."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drummix.campaign import load_sweep
from drummix.presets import ParameterError

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("text,name", [
    ("cohesion = [0]\nbafle_ratio = [0.5]\n", "bafle_ratio"),   # unknown key (typo)
    ("baffle_ratio = [0.5, 1.0]\n", "baffle_ratio"),             # L_b/R >= 1
    ("cohesion = []\n", "cohesion"),                             # empty list
    ("cohesion = [1500, -1]\n", "cohesion"),                     # negative cohesion
    ("rpm = [0]\n", "rpm"),
    ("[options]\nparticels = 10\n", "particels"),
    ("cohesion = [1500\n", "sweep file"),                        # not TOML
])
def test_bad_sweep_files_are_refused(tmp_path, text, name):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ParameterError, match=name):
        load_sweep(p)


def test_default_sweep_is_the_papers():
    s = load_sweep(None)
    cases = s.cases()
    # 3 cohesions x (1 no-baffle case + 6 baffle lengths x 4 baffles)
    assert len(cases) == 3 * 7
    assert {c["cohesion"] for c in cases} == {0.0, 1500.0, 4500.0}
    assert sorted({c["baffle_ratio"] for c in cases}) == [0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75]


MICRO = """
cohesion = [0, 4500]
baffle_ratio = [0.5]
baffle_count = [2]
rpm = [20]
max_time = 0.6
stop_when_mixed = 0
checkpoint_interval = 0.2
[options]
radius = 0.05
length = 0.03
particles = 80
record_interval = 0.1
snapshot_interval = 1.0
vtk_interval = 0.0
timing = true
"""

COMPARED = ["case", "cohesion", "baffle_ratio", "t_mix_lacey", "t_half_lacey", "lacey_at_half_cap", "final_lacey",
            "final_entropy", "simulated_time",
            "angle_of_repose", "active_thickness", "fill_fraction"]


def campaign(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "drummix.campaign", *args], cwd=REPO,
                            env=dict(os.environ, PYTHONPATH=str(REPO / "scripts"), OMP_NUM_THREADS="1"),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)


def summary(results: Path) -> list[dict]:
    with open(results / "summary.csv") as f:
        return [{k: r[k] for k in COMPARED} for r in csv.DictReader(f)]


def micro_sweep(tmp_path: Path) -> Path:
    sweep = tmp_path / "micro.toml"
    sweep.write_text(MICRO)
    return sweep


def run_uninterrupted(sweep: Path, root: Path) -> str:
    """The micro campaign run locally in one go; its output."""
    p = campaign("run", str(sweep), "--dir", str(root), "--poll", "1")
    out, _ = p.communicate(timeout=900)
    assert p.returncode == 0, out[-3000:]
    return out


def aggregated(sweep: Path, root: Path, results: Path) -> list[dict]:
    q = campaign("aggregate", str(sweep), "--dir", str(root), "--results", str(results))
    o, _ = q.communicate(timeout=300)
    assert q.returncode == 0, o[-3000:]
    return summary(results)


def test_micro_campaign_kill_resume_equals_uninterrupted(tmp_path):
    sweep = micro_sweep(tmp_path)
    assert "2 done" in run_uninterrupted(sweep, tmp_path / "a")
    # killed once a checkpoint exists, then resumed
    p = campaign("run", str(sweep), "--dir", str(tmp_path / "b"), "--poll", "1", start_new_session=True)
    deadline = time.time() + 600
    while not list((tmp_path / "b" / "cases").glob("*/checkpoint.json")):
        assert time.time() < deadline and p.poll() is None, "no checkpoint appeared"
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    interrupted = [d.name for d in (tmp_path / "b" / "cases").iterdir() if not (d / "summary.json").exists()]
    assert interrupted  # the kill really cut a case short
    checkpointed = [n for n in interrupted if (tmp_path / "b" / "cases" / n / "checkpoint.json").exists()]
    p = campaign("run", str(sweep), "--dir", str(tmp_path / "b"), "--poll", "1")
    out, _ = p.communicate(timeout=900)
    assert p.returncode == 0, out[-3000:]
    # aggregate both and compare
    a, b = aggregated(sweep, tmp_path / "a", tmp_path / "results-a"), aggregated(sweep, tmp_path / "b", tmp_path / "results-b")
    assert len(a) == 2 and a == b
    # The resumed cases say so, with the commit that ran the rest; the others have no resumption.
    assert checkpointed
    for d in (tmp_path / "b" / "cases").iterdir():
        s = json.loads((d / "summary.json").read_text())
        if d.name in checkpointed:
            assert len(s["resumed"]) == 1 and s["resumed"][0]["commit"] == s["commit"], s.get("resumed")
            assert s["resumed"][0]["time"] > 0 and s["resumed"][0]["record"] > 0
            # the checkpoint carried the time spent in steps: counted across the resumption
            assert 0 < s["wall_time_stepping"] <= s["wall_time_rotation"], s["wall_time_stepping"]
            # --timing across the kill: timing.csv cut back to the checkpoint, then one row a record
            # (none twice, none lost), ending at the summary's steps; engine times for the whole run
            rows = list(csv.DictReader((d / "timing.csv").open()))
            assert [int(r["record"]) for r in rows] == list(range(len(rows))) and len(rows) == 7  # t = 0 .. 0.6 s
            assert int(rows[-1]["steps"]) == s["steps"] and s["engine_seconds"]
        else:
            assert "resumed" not in s
    for f in ("t_mix_vs_baffle_length.png", "mixing_curves.png", "final_snapshots.png"):
        assert (tmp_path / "results-b" / f).stat().st_size > 1000
    # a further run skips the finished cases
    p = campaign("run", str(sweep), "--dir", str(tmp_path / "b"), "--poll", "1")
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 0 and "2 done" in out


def _processes_mentioning(text: str) -> list[int]:
    """Processes (not this one) whose command line or environment contains text: yade-batch names
    the campaign folder in its arguments, each job in its environment (YADE_BATCH=<table>:<line>)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                if text.encode() in (d / "cmdline").read_bytes() + (d / "environ").read_bytes():
                    out.append(int(d.name))
            except OSError:
                pass
    return out


def _jobs_of(root: Path) -> list[int]:
    out = []
    for pid in _processes_mentioning(str(root)):
        try:
            if b"YADE_BATCH=" in Path(f"/proc/{pid}/environ").read_bytes():
                out.append(pid)
        except OSError:
            pass
    return out


def test_a_study_killed_mid_way_resumes_on_a_fresh_clone_from_its_committed_results(tmp_path):
    """The machine is lost mid-study: the campaign publishing into a git repository is killed
    (with all its processes) once its first case is committed; a fresh clone of that repository
    and a fresh campaign folder (a new machine) then finish the study, running only the case
    that was not committed, and the aggregated summary equals an uninterrupted run's."""
    sweep = micro_sweep(tmp_path)
    assert "2 done" in run_uninterrupted(sweep, tmp_path / "a")
    repo = tmp_path / "repo"
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    for k, v in (("user.email", "t@example.org"), ("user.name", "t")):
        subprocess.run(["git", "-C", str(repo), "config", k, v], check=True)
    (repo / "README").write_text("study\n")
    subprocess.run(["git", "-C", str(repo), "add", "README"], check=True)
    subprocess.run(["git", "-C", str(repo), "commit", "-qm", "start"], check=True)
    p = campaign("run", str(sweep), "--dir", str(tmp_path / "b"), "--poll", "0.5", "--publish", str(repo / "results" / "study"),
                 "--git-commit", start_new_session=True)
    log = lambda r: subprocess.run(["git", "-C", str(r), "log", "--format=%s"], capture_output=True, text=True).stdout  # noqa: E731
    deadline = time.time() + 600
    while "study: case " not in log(repo):
        assert time.time() < deadline and p.poll() is None, "no case was committed"
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    assert log(repo).count("study: case ") == 1  # killed with the second case unfinished
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], check=True)
    for k, v in (("user.email", "t@example.org"), ("user.name", "t")):
        subprocess.run(["git", "-C", str(clone), "config", k, v], check=True)
    p = campaign("run", str(sweep), "--dir", str(tmp_path / "c"), "--poll", "0.5", "--publish", str(clone / "results" / "study"),
                 "--git-commit")
    out, _ = p.communicate(timeout=900)
    assert p.returncode == 0, out[-3000:]
    assert len(list((tmp_path / "c" / "cases").iterdir())) == 1  # only the uncommitted case ran here
    assert log(clone).count("study: case ") == 2
    q = campaign("aggregate", str(sweep), "--dir", str(tmp_path / "c"), "--published", str(clone / "results" / "study"),
                 "--results", str(tmp_path / "results-c"))
    o, _ = q.communicate(timeout=300)
    assert q.returncode == 0, o[-3000:]
    assert summary(tmp_path / "results-c") == aggregated(sweep, tmp_path / "a", tmp_path / "results-a")


def test_a_driver_sent_sigterm_stops_its_jobs(tmp_path):
    """A SIGTERM to the driver alone (kill, a closed terminal's SIGHUP alike, a scheduler's
    limit) must not leave yade-batch and its jobs running unwatched: a new driver would run the
    same cases beside them. Once a job runs (a process with the campaign's YADE_BATCH in its
    environment), the driver is sent SIGTERM: it exits with 128 + 15, and no process names the
    campaign folder any more, in its arguments or its environment (yade-batch itself does not
    stop its jobs: without the driver's handler one was seen running on), and the lock is gone."""
    sweep = micro_sweep(tmp_path)
    root = tmp_path / "c"
    p = campaign("run", str(sweep), "--dir", str(root), "--poll", "1")
    deadline = time.time() + 300
    while not _jobs_of(root):
        assert time.time() < deadline and p.poll() is None, "no job started"
        time.sleep(0.2)
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=120)
    assert p.returncode == 128 + signal.SIGTERM
    assert [q for q in _processes_mentioning(str(root)) if q != p.pid] == []
    assert not (root / "campaign.lock").exists()


def test_a_signal_waits_for_a_deferred_block_and_is_ignored_while_stopping():
    """Inside deferred() (the publish's git commands) a SIGTERM takes effect when the block ends,
    not in the middle (a killed git can leave the repository locked); after hold() (the driver
    stopping its jobs) one is ignored; outside both it ends the driver as SystemExit(143)."""
    from drummix.campaign import deferred, stopped_by_signals
    with stopped_by_signals() as signals:
        reached = False
        with pytest.raises(SystemExit) as e:
            with deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.1)
                reached = True
        assert reached and e.value.code == 128 + signal.SIGTERM
        with pytest.raises(SystemExit):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)
        signals.hold()
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.1)  # ignored
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_slurm_task_script_runs_each_case_with_its_options(tmp_path):
    """The array script names every case once, with run_drum.py flags for the sweep's values
    (store_true options as bare flags, others with their values), its own output folder, and
    the sbatch options asked for; bad options are refused by name."""
    import shlex
    from drummix import campaign as cp, slurm
    from drummix.presets import ParameterError
    s = cp.load_sweep(None)
    cases = s.cases()[:3]
    opts = slurm.SlurmOptions(partition="short", account="proj1", time_limit="01:00:00", cpus_per_task=2,
                              extra=("--qos=low",))
    text = slurm.task_script(tmp_path, cases, cp.fixed_options(s), opts, "drummix-x")
    assert f"#SBATCH --array=0-{len(cases) - 1}" in text
    for a in ("--cpus-per-task=2", "--partition=short", "--account=proj1", "--time=01:00:00", "--qos=low", "--requeue"):
        assert f"#SBATCH {a}" in text
    for i, c in enumerate(cases):
        line = next(x for x in text.splitlines() if x.strip().startswith(f"{i})"))
        args = shlex.split(line.split("args=(", 1)[1].rsplit(")", 1)[0])
        assert args[args.index("--out") + 1] == str(tmp_path / "cases" / c["description"])
        assert float(args[args.index("--cohesion") + 1]) == c["cohesion"]
        assert float(args[args.index("--baffle-ratio") + 1]) == c["baffle_ratio"]
        assert args[args.index("--seed") + 1] == str(c["seed"])
        assert "--quiet" in args and args.count("--quiet") == 1
        assert float(args[args.index("--duration") + 1]) == s.max_time
    assert slurm.option_flags({"resume": False, "end_walls": True, "particles": 100}) == ["--no-resume", "--end-walls", "--particles", "100"]
    with pytest.raises(ParameterError, match="'nosuch'"):
        slurm.option_flags({"nosuch": 1})
    with pytest.raises(ParameterError, match="job threads 0"):
        slurm.SlurmOptions(cpus_per_task=0).validate()
    with pytest.raises(ParameterError, match="partition"):
        slurm.SlurmOptions(partition="a b").validate()


def test_a_different_sweep_into_a_campaign_folder_is_refused(tmp_path):
    """The folder keeps the sweep it was run with: another one is refused with the difference
    named (before anything runs), and status/aggregate without a sweep file use the saved one."""
    from drummix import campaign as cp
    from drummix.presets import ParameterError
    sweep = tmp_path / "micro.toml"
    sweep.write_text(MICRO)
    s = cp.load_sweep(sweep)
    cp.start(s, tmp_path / "c")
    assert cp.folder_sweep(tmp_path / "c", None) == s
    other = tmp_path / "other.toml"
    other.write_text(MICRO.replace("max_time = 0.6", "max_time = 0.9").replace("particles = 80", "particles = 90"))
    with pytest.raises(ParameterError, match=r"max_time: 0.6 -> 0.9; options.particles: 80 -> 90"):
        cp.folder_sweep(tmp_path / "c", cp.load_sweep(other))
    p = campaign("run", str(other), "--dir", str(tmp_path / "c"))
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 2 and "holds a different sweep" in out and not (tmp_path / "c" / "cases").exists()


def test_a_case_run_with_other_options_is_never_reused(tmp_path):
    """A case folder whose params.json says another particle count (or any option that changes
    the run) is refused by name instead of being counted as done."""
    from drummix import campaign as cp
    from drummix.presets import ParameterError
    sweep = tmp_path / "micro.toml"
    sweep.write_text(MICRO)
    s = cp.load_sweep(sweep)
    c = s.cases()[0]
    d = tmp_path / "c" / "cases" / c["description"]
    d.mkdir(parents=True)
    params = dict(cp.expected_parameters(s, c), particles=50)
    (d / "params.json").write_text(json.dumps({"parameters": params}))
    (d / "summary.json").write_text("{}")
    with pytest.raises(ParameterError, match=r"particles: 50 -> 80"):
        cp.finished_case(s, tmp_path / "c", c, None)
    (d / "params.json").write_text(json.dumps({"parameters": dict(params, particles=80)}))
    assert cp.finished_case(s, tmp_path / "c", c, None) == d


def test_publish_commits_each_case_and_a_fresh_folder_skips_published_cases(tmp_path):
    """Light results copied to a folder inside a git repository, one commit per case; a campaign
    in a new folder (a new machine) counts them as done; aggregate reads them."""
    from drummix import campaign as cp
    sweep = tmp_path / "micro.toml"
    sweep.write_text(MICRO)
    s = cp.load_sweep(sweep)
    root = tmp_path / "c"
    for c in s.cases():  # finished runs, as run_drum.py leaves them
        d = root / "cases" / c["description"]
        d.mkdir(parents=True)
        (d / "params.json").write_text(json.dumps({"parameters": cp.expected_parameters(s, c), "preset": {"drum_radius": 0.05}}))
        (d / "summary.json").write_text(json.dumps(dict(t_mix_lacey=None, t_mix_entropy=None, t_mix_lacey_revolutions=None,
                                                        final_lacey=0.5, final_entropy=0.4, fill_fraction=0.3,
                                                        wall_time_rotation=1.0, wall_time_build_and_settle=1.0,
                                                        particle_steps_per_second=1e5, commit="abc1234")))
        (d / "timeseries.csv").write_text("record,time,lacey\n0,0.0,0.1\n1,0.3,0.6\n2,0.6,0.7\n")
    repo = tmp_path / "repo"
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    for k, v in (("user.email", "t@example.org"), ("user.name", "t")):
        subprocess.run(["git", "-C", str(repo), "config", k, v], check=True)
    new = cp.publish(s, root, repo / "results" / "study", git_commit=True)
    assert sorted(new) == sorted(c["description"] for c in s.cases())
    log = subprocess.run(["git", "-C", str(repo), "log", "--format=%s"], capture_output=True, text=True).stdout.split("\n")
    assert sum(x.startswith("study: case ") for x in log) == 2
    calls = []
    real_run = cp.subprocess.run
    cp.subprocess.run = lambda *a, **k: calls.append(a) or real_run(*a, **k)
    try:
        assert cp.publish(s, root, repo / "results" / "study", git_commit=True) == []  # nothing new
    finally:
        cp.subprocess.run = real_run
    assert calls == []  # and git is not asked again about cases it has seen committed (every poll)
    fresh = tmp_path / "fresh"
    for c in s.cases():
        assert cp.finished_case(s, fresh, c, repo / "results" / "study") is not None
    assert "2 done" in cp.status_line(s, fresh, repo / "results" / "study")
    rows = cp.aggregate(s, fresh, tmp_path / "res", repo / "results" / "study")
    assert len(rows) == 2 and (tmp_path / "res" / "claims.md").exists()
    assert all(r["t_half_lacey"] == 0.3 for r in rows)  # the first record at M >= 0.5 that stays there


def test_publish_waits_for_a_held_index_lock_and_a_running_campaign_survives_a_failed_one(tmp_path, capsys):
    """A user committing in the clone a study publishes to holds .git/index.lock for a moment: the
    publish waits for it; while the campaign runs, a publish that still fails is a warning for the
    next poll, not an exception that would stop the jobs."""
    import threading
    from drummix import campaign as cp
    sweep = tmp_path / "micro.toml"
    sweep.write_text(MICRO)
    s = cp.load_sweep(sweep)
    root = tmp_path / "c"
    for c in s.cases():
        d = root / "cases" / c["description"]
        d.mkdir(parents=True)
        (d / "params.json").write_text(json.dumps({"parameters": cp.expected_parameters(s, c)}))
        (d / "summary.json").write_text(json.dumps(dict(t_mix_lacey=None, commit="abc1234")))
    repo = tmp_path / "repo"
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    for k, v in (("user.email", "t@example.org"), ("user.name", "t")):
        subprocess.run(["git", "-C", str(repo), "config", k, v], check=True)
    lock = repo / ".git" / "index.lock"
    lock.write_text("")
    threading.Timer(1.5, lock.unlink).start()  # the other git finishes after 1.5 s
    assert len(cp.publish(s, root, repo / "results" / "study", git_commit=True)) == 2
    log = subprocess.run(["git", "-C", str(repo), "log", "--format=%s"], capture_output=True, text=True).stdout
    assert log.count("study: case ") == 2
    # a lock that is never released: the running campaign's publish warns and returns nothing
    d = root / "cases" / s.cases()[0]["description"]
    (d / "summary.json").write_text(json.dumps(dict(t_mix_lacey=1.0, commit="abc1234")))
    lock.write_text("")
    orig = cp._git_waiting_for_lock
    cp._git_waiting_for_lock = lambda cmd, wait=60.0: orig(cmd, wait=0.2)
    try:
        assert cp.publish(s, root, repo / "results" / "study", True, keep_going=True) == []
    finally:
        cp._git_waiting_for_lock = orig
        lock.unlink()
    assert "index.lock" in capsys.readouterr().err
    assert cp.publish(s, root, repo / "results" / "study", git_commit=True) == [s.cases()[0]["description"]]


def test_status_eta_from_the_finished_cases_wall_times(tmp_path):
    """The ETA comes from the finished cases' recorded wall times: remaining cases x their mean,
    `jobs` at a time (hand-computed here), never from a driver's own pace (a driver that resumed a
    case near its end once said 5.4 h for a 26 h sweep)."""
    from drummix import campaign as cp
    sweep = tmp_path / "micro.toml"
    sweep.write_text(MICRO)
    s = cp.load_sweep(sweep)
    root = tmp_path / "c"
    first = s.cases()[0]
    d = root / "cases" / first["description"]
    d.mkdir(parents=True)
    (d / "params.json").write_text(json.dumps({"parameters": cp.expected_parameters(s, first)}))
    (d / "summary.json").write_text(json.dumps(dict(wall_time_rotation=4300.0, wall_time_build_and_settle=20.0)))
    assert len(s.cases()) == 2
    line = cp.status_line(s, root, None, jobs=1)
    assert "1 done" in line and "ETA 72 min (1 cases x 72 min, 1 at a time)" in line, line
    # a status query, with no jobs given: the started cases (none: one at a time)
    assert "ETA 72 min (1 cases x 72 min, 1 at a time)" in cp.status_line(s, root)
    assert cp.eta_text([3600.0, 7200.0], 62, 2) == "46.5 h (62 cases x 90 min, 2 at a time)"
    # The started case's progress: none recorded yet, then its time series' last row.
    second = s.cases()[1]
    e = root / "cases" / second["description"]
    e.mkdir(parents=True)
    (e / "params.json").write_text(json.dumps({"parameters": cp.expected_parameters(s, second)}))
    assert cp.started_lines(s, root) == [f"  {second['description']}: no record yet"]
    (e / "timeseries.csv").write_text("record,time,lacey\n0,0.0,0.01\n1,0.25,0.123\n")
    assert cp.started_lines(s, root) == [f"  {second['description']}: t = 0.2 s of at most {s.max_time:g} s, Lacey 0.12"]
    assert cp.eta_text([], 3, 2) == "unknown" and cp.eta_text([10.0], 0, 2) == "0 s"


def test_aggregate_does_not_overwrite_committed_results(tmp_path):
    """results/summary.csv is committed: an aggregate that would change it is refused unless
    --overwrite, and the file is left as it was."""
    from drummix.campaign import tracked_by_git
    target = REPO / "results" / "summary.csv"
    if not tracked_by_git(target):
        pytest.skip("results/summary.csv is not committed in this checkout (nothing to protect)")
    before = target.read_bytes()
    sweep = tmp_path / "micro.toml"
    sweep.write_text(MICRO)
    p = campaign("aggregate", str(sweep), "--dir", str(tmp_path / "empty"), "--results", str(REPO / "results"))
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 2 and "is committed and would change" in out
    assert target.read_bytes() == before


def test_sweep_options_the_sweep_sets_itself_are_refused():
    from drummix import campaign as cp
    from drummix.presets import ParameterError
    for key in ("duration", "resume", "quiet", "seed"):
        with pytest.raises(ParameterError, match=f"options.{key}"):
            cp.Sweep(options={key: 1}).validate()


def test_an_option_newer_than_a_run_counts_as_its_default(tmp_path):
    """A run made before an option existed ran with that option's default: not a different case."""
    from drummix import campaign as cp
    s = cp.load_sweep(None)
    c = s.cases()[0]
    d = tmp_path / "case"
    d.mkdir()
    params = cp.expected_parameters(s, c)
    params.pop("no_states")  # as if the option came later
    (d / "params.json").write_text(json.dumps({"parameters": params}))
    assert cp.identity_difference(d, cp.expected_parameters(s, c)) == []
    params["no_states"] = True
    (d / "params.json").write_text(json.dumps({"parameters": params}))
    assert cp.identity_difference(d, cp.expected_parameters(s, c)) == ["no_states: True -> False"]


def test_slurm_task_killed_by_a_signal_is_interrupted_not_failed(tmp_path):
    from drummix import slurm
    (tmp_path / "slurm" / "exit").mkdir(parents=True)
    (tmp_path / "cases" / "a").mkdir(parents=True)
    (tmp_path / "cases" / "a" / "params.json").write_text("{}")
    (tmp_path / "cases" / "b").mkdir(parents=True)
    (tmp_path / "cases" / "b" / "params.json").write_text("{}")
    (tmp_path / "slurm" / "exit" / "a").write_text("143\n")  # SIGTERM from the scheduler
    (tmp_path / "slurm" / "exit" / "b").write_text("1\n")
    assert slurm.case_states(tmp_path, ["a", "b", "c"]) == {"a": "interrupted", "b": "failed", "c": "left"}


def test_slurm_settings_from_the_sweep_file_are_not_its_identity(tmp_path):
    """[slurm] in a sweep file gives the SLURM flags' defaults; a sweep that differs only there is
    the same sweep; bad values are refused by name."""
    from drummix import campaign as cp
    from drummix.presets import ParameterError
    f = tmp_path / "s.toml"
    f.write_text(MICRO + '\n[slurm]\npartition = "short"\ntime_limit = "01:00:00"\nsbatch_options = ["--qos=low"]\n')
    s = cp.load_sweep(f)
    assert s.slurm == {"partition": "short", "time_limit": "01:00:00", "sbatch_options": ["--qos=low"]}
    g = tmp_path / "plain.toml"
    g.write_text(MICRO)
    assert cp.sweep_difference(s, cp.load_sweep(g)) == []
    f.write_text(MICRO + '\n[slurm]\npartition = 3\n')
    with pytest.raises(ParameterError, match="slurm.partition=3"):
        cp.load_sweep(f)


def test_aggregate_writes_the_marked_section_of_a_report(tmp_path):
    """--report FILE rewrites only the section between the markers (here of an empty campaign:
    0 of the micro sweep's 2 runs); a file without them is refused by name before anything of it
    changes."""
    sweep = micro_sweep(tmp_path)
    report = tmp_path / "REPORT.md"
    report.write_text("# Mine\n\nprose\n<!-- campaign-aggregate: begin -->\nold\n<!-- campaign-aggregate: end -->\nmore prose\n")
    p = campaign("aggregate", str(sweep), "--dir", str(tmp_path / "empty"), "--results", str(tmp_path / "res"),
                 "--report", str(report))
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 0, out
    text = report.read_text()
    assert text.startswith("# Mine\n\nprose\n<!-- campaign-aggregate: begin -->\n0 of 2 runs finished. Aggregated at ")
    assert text.endswith("<!-- campaign-aggregate: end -->\nmore prose\n") and "old" not in text
    bare = tmp_path / "bare.md"
    bare.write_text("# No markers\n")
    p = campaign("aggregate", str(sweep), "--dir", str(tmp_path / "empty"), "--results", str(tmp_path / "res"),
                 "--report", str(bare))
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 2 and "<!-- campaign-aggregate: begin -->" in out and bare.read_text() == "# No markers\n"


def test_report_is_refused_for_a_sweep_the_tables_cannot_hold(tmp_path):
    """Two baffle counts: the report's tables compare cohesions and lengths at one count, so
    --report is refused by name, not skipped in silence."""
    sweep = tmp_path / "two.toml"
    sweep.write_text(MICRO.replace("baffle_count = [2]", "baffle_count = [2, 4]"))
    report = tmp_path / "R.md"
    report.write_text("<!-- campaign-aggregate: begin -->\n<!-- campaign-aggregate: end -->\n")
    p = campaign("aggregate", str(sweep), "--dir", str(tmp_path / "empty"), "--results", str(tmp_path / "res"),
                 "--report", str(report))
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 2 and f"--report {report}" in out and "varies the baffle count" in out


def test_aggregate_takes_the_trees_provenance_before_writing(tmp_path, monkeypatch):
    """The commit and dirtiness recorded are the tree's before aggregate wrote anything: with
    --results inside the clone, its own new files would otherwise mark every aggregate dirty.
    Checked by the order: when provenance() is asked, no output exists yet."""
    import drummix.campaign as cp
    results, report = tmp_path / "res", tmp_path / "R.md"
    report.write_text("<!-- campaign-aggregate: begin -->\n<!-- campaign-aggregate: end -->\n")
    seen: list[list[str]] = []

    def provenance(argv):
        seen.append(sorted(p.name for p in results.glob("*")) if results.exists() else [])
        seen[-1].append(report.read_text())
        return dict(command="aggregate", commit="0" * 40, dirty=False)
    monkeypatch.setattr(cp, "provenance", provenance)
    cp.aggregate(load_sweep(micro_sweep(tmp_path)), tmp_path / "empty", results, report=report)
    assert seen == [["<!-- campaign-aggregate: begin -->\n<!-- campaign-aggregate: end -->\n"]]
    assert (results / "summary.csv").exists() and "Aggregated at 0000000 by `aggregate`" in report.read_text()
