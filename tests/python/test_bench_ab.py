"""bench/ab_builds.py: the same-round ratios it reports, its trajectory check and its input errors
(the benchmark itself is not a test; one tiny window runs end to end)."""
from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from conftest import REPO, run_yade_script

spec = importlib.util.spec_from_file_location("ab_builds", REPO / "bench" / "ab_builds.py")
ab = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ab)


def rows(rates_a, rates_b, digest_b="x"):
    out = []
    for k, (a, b) in enumerate(zip(rates_a, rates_b)):
        out.append(dict(state="s", round=k, build="a", particle_steps_per_second=a, digest="x"))
        out.append(dict(state="s", round=k, build="b", particle_steps_per_second=b, digest=digest_b))
    return out


def test_ratios_are_taken_within_rounds():
    """A VM that halves its speed in round 2 halves both builds: the same-round ratios are 1.2,
    1.2 and 1.5 (median 1.2), although the best-of ratio would be 1.8 / 1.0 = 1.8 and the
    median-of-rates one 1.2 / 1.0 (hand calculation)."""
    s = ab.summarize(rows([1.0, 0.5, 1.0], [1.2, 0.6, 1.5]))["s"]
    assert s["ratio_median"] == pytest.approx(1.2) and s["ratio_min"] == pytest.approx(1.2)
    assert s["ratio_max"] == pytest.approx(1.5) and s["rounds"] == 3
    assert s["a_best"] == 1.0 and s["b_best"] == 1.5 and s["b_median"] == 1.2
    assert s["same_trajectory"]


def test_a_different_trajectory_is_reported():
    assert not ab.summarize(rows([1.0], [1.0], digest_b="y"))["s"]["same_trajectory"]


@pytest.mark.parametrize("flag,value", [("--steps", "0"), ("--rounds", "0"), ("--warmup", "-1")])
def test_bad_counts_are_refused_by_name(flag, value, capsys, tmp_path):
    state = tmp_path / "s.yade"
    state.write_text("")
    with pytest.raises(SystemExit):
        ab.main(["--a", str(REPO), "--state", str(state), flag, value])
    assert f"{flag} = {value}" in capsys.readouterr().err


def test_missing_state_and_build_are_refused(capsys, tmp_path):
    with pytest.raises(SystemExit):
        ab.main(["--a", str(REPO), "--state", str(tmp_path / "none.yade")])
    assert "no such file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        ab.main(["--a", str(tmp_path), "--state", str(tmp_path / "none.yade")])
    assert "not a drummix clone" in capsys.readouterr().err


@pytest.fixture(scope="module")
def tiny_state(tmp_path_factory):
    """A saved scene of a few spheres falling on a facet."""
    tmp_path = tmp_path_factory.mktemp("tiny")
    make = tmp_path / "make.py"
    state = tmp_path / "scene.yade"
    make.write_text(f"""
from yade import O, utils
from yade.wrapper import *
O.bodies.append([utils.sphere((0.01 * i, 0, 0.05 + 0.005 * i), 0.004) for i in range(5)])
O.bodies.append(utils.facet([(-1, -1, 0), (1, -1, 0), (0, 1, 0)], fixed=True))
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                             [Law2_ScGeom_FrictPhys_CundallStrack()]), NewtonIntegrator(gravity=(0, 0, -9.81))]
O.dt = 1e-5
O.save({str(state)!r})
""")
    proc = run_yade_script(make)
    assert proc.returncode == 0 and state.exists(), proc.stderr[-2000:]
    return state


def test_one_build_against_itself_end_to_end(tiny_state, tmp_path):
    """A saved scene of a few spheres on a facet, this clone against itself: one window each,
    the same trajectory (same digest), a ratio near 1 is not asserted (timing noise); no warm-up
    (O.run(0) would never return)."""
    state = tiny_state
    out = tmp_path / "ab.json"
    assert ab.main(["--a", str(REPO), "--b", str(REPO), "--state", str(state), "--steps", "50", "--warmup", "0",
                    "--rounds", "1", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    s = data["summary"][str(state)]
    assert s["same_trajectory"] and s["rounds"] == 1
    assert {w["particles"] for w in data["windows"]} == {5}
    assert data["a_commit"] == data["b_commit"] != "unknown"
    # Two settings of one build: gravity changed in B's windows only, so B ends elsewhere; refused
    # unless allowed; a setting naming no engine of the scene fails the window.
    base = ["--a", str(REPO), "--b", str(REPO), "--state", str(state), "--steps", "50", "--warmup", "0", "--rounds", "1"]
    assert ab.main(base + ["--b-set", "NewtonIntegrator.gravity=(0, 0, -1)"]) == 1
    assert ab.main(base + ["--b-set", "NewtonIntegrator.gravity=(0, 0, -1)", "--allow-differences"]) == 0
    with pytest.raises(RuntimeError, match="no engine GridCollider"):
        ab.main(base + ["--b-set", "GridCollider.maxSweepFactor=4"])


def test_windows_on_two_threads_end_to_end(tiny_state, tmp_path, capsys):
    """--threads 2: the timed windows run on two threads (as YADE reports them), the trajectories
    are compared on separate one-thread windows (several threads' force sums differ in the last
    bits); refused with --concurrent (four threads on two CPUs) and below 1."""
    out = tmp_path / "ab.json"
    base = ["--a", str(REPO), "--b", str(REPO), "--state", str(tiny_state), "--steps", "50", "--warmup", "0", "--rounds", "2"]
    assert ab.main(base + ["--threads", "2", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["threads"] == 2 and [w["omp_threads"] for w in data["windows"]] == [2] * 4
    assert [c["omp_threads"] for c in data["checks"]] == [1, 1] and data["summary"][str(tiny_state)]["same_trajectory"]
    assert ab.main(base + ["--threads", "2", "--b-set", "NewtonIntegrator.gravity=(0, 0, -1)"]) == 1
    for extra, message in ((["--threads", "2", "--concurrent", "1"], "--threads 2 with --concurrent"), (["--threads", "0"], "--threads = 0")):
        with pytest.raises(SystemExit):
            ab.main(base + extra)
        assert message in capsys.readouterr().err


def test_concurrent_windows_end_to_end(tiny_state, tmp_path):
    """--concurrent: A and B run at the same time on one CPU (the other one in the second round,
    where B is launched first), each for half a second from a common start, in one O.run each,
    and each window is reported under its own build; the trajectories are
    compared on one sequential pair of fixed windows, so a setting that changes B's is still
    caught."""
    out = tmp_path / "ab.json"
    base = ["--a", str(REPO), "--b", str(REPO), "--state", str(tiny_state), "--steps", "50", "--warmup", "0", "--rounds", "2"]
    assert ab.main(base + ["--concurrent", "0.5", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["concurrent"] == 0.5 and data["summary"][str(tiny_state)]["rounds"] == 2
    assert [(w["round"], w["build"], w["cpu"]) for w in data["windows"]] == [(0, "a", 0), (0, "b", 0), (1, "a", 1), (1, "b", 1)]
    assert all(w["steps"] >= 50 and w["wall"] >= 0.5 for w in data["windows"])
    assert [c["steps"] for c in data["checks"]] == [50, 50] and data["summary"][str(tiny_state)]["same_trajectory"]
    assert ab.main(base + ["--concurrent", "0.5", "--b-set", "NewtonIntegrator.gravity=(0, 0, -1)"]) == 1
    assert ab.main(base + ["--concurrent", "0.5", "--b-set", "NewtonIntegrator.gravity=(0, 0, -1)", "--allow-differences",
                           "--out", str(out)]) == 0
    windows = json.loads(out.read_text())["windows"]
    assert [w["settings"] for w in windows if w["build"] == "b"] == [["NewtonIntegrator.gravity=(0, 0, -1)"]] * 2
    assert [w["settings"] for w in windows if w["build"] == "a"] == [[]] * 2


def test_a_window_saved_after_its_warm_up_is_taken_up_at_that_instant(tiny_state, tmp_path):
    """window.py --save: the scene after 30 warm-up steps, loaded by another window with no
    warm-up, runs on to the same end as the first window (20 more steps): the same digest."""
    for name in ("aged.yade", "aged.yade.bz2"):  # the compressed one loads only if saved compressed
        saved = tmp_path / name
        first = ab.window(REPO, tiny_state, 20, 30, ["--save=" + str(saved)])
        assert saved.exists() and not list(tmp_path.glob(".part-*"))
        again = ab.window(REPO, saved, 20, 0)
        assert again["digest"] == first["digest"]
    assert (tmp_path / "aged.yade.bz2").read_bytes()[:3] == b"BZh"


@pytest.mark.parametrize("value", ["0", "-1", "inf"])
def test_bad_concurrent_durations_are_refused(capsys, tmp_path, value):
    state = tmp_path / "s.yade"
    state.write_text("")
    with pytest.raises(SystemExit):
        ab.main(["--a", str(REPO), "--state", str(state), "--concurrent", value])
    assert f"--concurrent = {float(value)}: must be > 0 s and finite" in capsys.readouterr().err


def test_differing_builds_fail_unless_allowed(monkeypatch, tmp_path):
    """main() returns 1 when a window of B ends elsewhere than A's (faked windows), 0 with
    --allow-differences; rounds alternate which build runs first."""
    state = tmp_path / "s.yade"
    state.write_text("")
    order = []

    def fake(build, st, steps, warmup, settings=None, threads=1):
        order.append(build)
        return dict(state=str(st), particle_steps_per_second=1.0, digest=str(build))

    monkeypatch.setattr(ab, "window", fake)
    other = tmp_path / "other"
    (other / "bin").mkdir(parents=True)
    (other / "bin" / "yade").write_text("")
    base = ["--a", str(REPO), "--b", str(other), "--state", str(state), "--rounds", "2"]
    assert ab.main(base) == 1
    assert order == [REPO, other, other, REPO]
    assert ab.main(base + ["--allow-differences"]) == 0


def test_malformed_settings_are_refused(capsys, tmp_path):
    state = tmp_path / "s.yade"
    state.write_text("")
    with pytest.raises(SystemExit):
        ab.main(["--a", str(REPO), "--state", str(state), "--b-set", "maxSweepFactor=4"])
    assert "expected CLASS.ATTR=VALUE" in capsys.readouterr().err


# bench/bench_vs_liggghts.py: a collider setting against the default within the same rounds.
spec_l = importlib.util.spec_from_file_location("bench_vs_liggghts", REPO / "bench" / "bench_vs_liggghts.py")
vs = importlib.util.module_from_spec(spec_l)
sys.modules["bench_vs_liggghts"] = vs  # (its dataclasses look their module up by name)
spec_l.loader.exec_module(vs)


def whole_run_rows():
    """Two rounds; the VM runs round 1 at half speed. LIGGGHTS 2.0 then 1.0; ours default 1.0 then
    0.5; ours with maxSweepFactor=3 1.2 then 0.7."""
    cap = {"maxSweepFactor": 3.0}
    out = []
    for k, (lig, default, capped) in enumerate([(2.0, 1.0, 1.2), (1.0, 0.5, 0.7)]):
        out += [dict(code="liggghts", round=k, psps=lig), dict(code="drummix", round=k, psps=default, collider_options={}),
                dict(code="drummix", round=k, psps=capped, collider_options=cap)]
    return out, cap


def test_whole_runs_compare_each_setting_within_its_rounds():
    """Hand calculation: ours / LIGGGHTS per round 0.5, 0.5 (default) and 0.6, 0.7 (capped, median
    0.65); capped / default per round 1.2 and 1.4 (median 1.3); best over best 1.2 / 2.0 = 0.6."""
    rows, cap = whole_run_rows()
    d, c = vs.summarise(rows, {}), vs.summarise(rows, cap)
    assert d["ratio"]["per_round"] == pytest.approx([0.5, 0.5]) and d["drummix"]["rounds"] == 2
    assert c["ratio"]["median"] == pytest.approx(0.65) and c["ratio"]["best_over_best"] == pytest.approx(0.6)
    assert c["liggghts"]["median"] == pytest.approx(1.5)
    a = vs.against_default(rows, cap)
    assert a["per_round"] == pytest.approx([1.2, 1.4]) and a["median"] == pytest.approx(1.3)
    assert a["min"] == pytest.approx(1.2) and a["max"] == pytest.approx(1.4)
    assert vs.against_text(a) == "1.30 (1.20–1.40)" and vs.against_text(None) == "–"


@pytest.mark.parametrize("flag,value", [("--threads", "0"), ("--threads", "a"), ("--length-factors", "1,x"), ("--length-factors", "")])
def test_bad_lists_are_refused_by_name(capsys, flag, value):
    with pytest.raises(SystemExit):
        vs.main([flag, value, "--no-render"])
    assert f"{flag} {value!r} (allowed: comma-separated positive integers)" in capsys.readouterr().err


def test_also_default_needs_a_collider_setting(capsys):
    with pytest.raises(SystemExit):
        vs.main(["--also-default", "--no-render"])
    assert "--also-default needs a --collider-option" in capsys.readouterr().err


def test_a_longer_drum_keeps_the_paper_drums_fill_and_facet_size(tmp_path):
    """The scaling series' drum F = 4: 4 x 60 mm long with 4 x 5500 particles, 12 rings of facets
    (so no facet is longer along the axis than the paper drum's, 20 mm), passed to our run; the
    paper drum (F = 1) uses the committed mesh and the run's own defaults."""
    from drummix.geometry import read_stl
    mesh = vs.mesh_for(4, tmp_path)
    cmd = vs.ours_command(tmp_path / "o", 1.0, 4, mesh)
    assert cmd[cmd.index("--length") + 1] == "0.24" and cmd[cmd.index("--particles") + 1] == "22000"
    assert "--length" not in vs.ours_command(tmp_path / "o", 1.0, 1, vs.mesh_for(1, tmp_path))
    y = read_stl(mesh).triangles[..., 1]  # (n, 3): each triangle's axial coordinates
    assert abs(float(y.max()) - 0.24) < 1e-6 and float(y.min()) > -1e-6  # binary STL: float32
    assert float((y.max(axis=1) - y.min(axis=1)).max()) <= 0.02 + 1e-6


def test_scaling_rows_give_the_cost_per_particle_step_relative_to_the_paper_drum():
    """Hand calculation: at F = 4 ours runs 1.0e6 p-steps/s against 1.25e6 at F = 1, so a
    particle-step costs 1.25 times as much; LIGGGHTS 2.0e6 against 2.0e6: 1.00."""
    def res(factor, ours, theirs):
        rows = [dict(code="drummix", round=0, psps=ours, particles=5500 * factor), dict(code="liggghts", round=0, psps=theirs)]
        return dict(threads=1, length_factor=factor, rows=rows, summary=vs.summarise(rows, None), provenance=dict(commit="abcdef0123"))
    rows = vs.scaling_rows([res(4, 1.0e6, 2.0e6), res(1, 1.25e6, 2.0e6)])
    assert [r["factor"] for r in rows] == [1, 4] and rows[1]["particles"] == 22000
    assert rows[1]["drummix_cost"] == pytest.approx(1.25) and rows[1]["liggghts_cost"] == pytest.approx(1.0)
    assert any("| 1 | 4 | 22000 |" in line for line in vs.scaling_table([res(4, 1.0e6, 2.0e6), res(1, 1.25e6, 2.0e6)]))
    assert vs.scaling_table([res(1, 1.25e6, 2.0e6)]) == []
    # the paper drum of another rotation time is not the base (a run's cost per step depends on its
    # phase), nor one run at once on one CPU (another method); paper-drum runs of a series without a
    # longer drum are not listed
    short, long_ = dict(res(4, 1.0e6, 2.0e6), duration=2.0), dict(res(1, 1.25e6, 2.0e6), duration=10.0)
    concurrent = dict(res(1, 0.6e6, 1.0e6), duration=2.0, concurrent=True)
    for other in (long_, concurrent):
        rows = vs.scaling_rows([short, other])
        assert [r["factor"] for r in rows] == [4] and rows[0]["drummix_cost"] is None


def test_breakdown_gives_each_codes_shares_of_the_rotation():
    """Hand calculation: ours over two rounds of 100 s and 120 s, the loop 60 s and 80 s (median
    70 s of a median 110 s rotation: 64 %), the collider 20 and 22 s (19 %), the recording 5 and
    7 s (5 %), 900 and 1100 collider runs (1000); LIGGGHTS 80 s, Pair 50 s (62 %), Neigh 10 s (12 %),
    300 builds (our collider in two engines of its class, which add up). Rows without the
    breakdown (older JSONs) give none, and no table."""
    ours = [dict(code="drummix", round=k, psps=1.0, rotation_seconds=t, recording_seconds=rec, collider_runs=runs,
                 engine_seconds={"VerletInteractionLoop": loop, "GridCollider": col / 2, "GridCollider #3": col / 2,
                                 "ForceResetter": 0.1})
            for k, (t, rec, runs, loop, col) in enumerate(((100, 5, 900, 60, 20), (120, 7, 1100, 80, 22)))]
    theirs = [dict(code="liggghts", round=0, psps=2.0, rotation_seconds=80.0, neighbour_builds=300,
                   sections={"Pair": 50.0, "Neigh": 10.0, "Other": 20.0})]
    b = vs.breakdown(ours)
    assert b["total"] == 110 and b["VerletInteractionLoop"] == 70 and b["GridCollider"] == 21 and b["runs"] == 1000
    assert b["recording"] == 6
    res = dict(threads=1, rows=ours + theirs, provenance=dict(commit="abcdef0123"), collider_options={})
    lines = vs.breakdown_table([res])
    assert "| 1 | drummix | 110 s | 1000 collider runs | VerletInteractionLoop 64%, GridCollider 19%, recording 5% | in turn | abcdef0 |" in lines
    assert "| 1 | liggghts | 80 s | 300 neighbour-list builds | Pair 62%, Other 25%, Neigh 12% | in turn | abcdef0 |" in lines
    assert not any("ForceResetter" in line for line in lines)  # below half a percent
    old = [dict(code="drummix", round=0, psps=1.0, rotation_seconds=100.0)]
    assert vs.breakdown(old) is None
    assert vs.breakdown_table([dict(res, rows=old + theirs)])[-1].startswith("| 1 | liggghts")
    assert vs.breakdown_table([dict(res, rows=old)]) == []


def test_the_table_names_the_collider_settings_each_run_recorded():
    """The collider column says what our runs used, read from their params.json: the sweep cap
    set by --collider-option, the scene's default (recorded: since b218370), or, for rows that
    recorded nothing (older JSON), the default of their time, YADE's sweeps."""
    cap, recorded = {"maxSweepFactor": 3.0, "targetInterv": 60}, {"maxSweepFactor": 3.0, "targetInterv": 60}

    def result(options, settings):
        rows = [dict(code="liggghts", round=0, psps=2.0), dict(code="drummix", round=0, psps=1.0, collider_options=options,
                                                              **({"collider_settings": settings} if settings else {}))]
        return dict(collider_options=options, rows=rows)
    assert vs.collider_text(result({}, recorded)) == "maxSweepFactor=3, targetInterv=60 (scene default)"
    assert vs.collider_text(result(cap, recorded)) == "maxSweepFactor=3, targetInterv=60 (set)"
    assert vs.collider_text(result({}, None)) == "maxSweepFactor=1, targetInterv=100 (scene default then)"
    assert vs.collider_text(result(cap, None)) == "maxSweepFactor=3, targetInterv=60"


def test_the_table_is_rendered_from_saved_results(tmp_path):
    """update_markdown rewrites only the marked table of the file, from every saved result,
    with the recorded collider settings; a file without the markers gets the section appended."""
    rows = [dict(code="liggghts", round=0, psps=2.0e6, particles=5500),
            dict(code="drummix", round=0, psps=1.2e6, particles=5500, collider_options={}, collider_settings={"maxSweepFactor": 3.0, "targetInterv": 60})]
    res = dict(threads=1, duration=10.0, rows=rows, summary=vs.summarise(rows, {}), cpu="test cpu", collider_options={},
               provenance=dict(commit="abcdef0123", command="bench/bench_vs_liggghts.py --rounds 1"))
    saved = tmp_path / "bench"
    saved.mkdir()
    (saved / "liggghts-1.json").write_text(json.dumps(res))
    md = tmp_path / "benchmarks.md"
    md.write_text(f"# Head\n\n{vs.BEGIN}\nold table\n{vs.END}\n\nTail\n")
    vs.update_markdown([], saved, md)
    text = md.read_text()
    assert text.startswith("# Head\n\n") and text.endswith("\n\nTail\n") and "old table" not in text
    assert "| 1 | maxSweepFactor=3, targetInterv=60 (scene default) | 1.2e+06 (1.2e+06) | 2e+06 (2e+06) | 0.60 (0.60) |" in text
    bare = tmp_path / "bare.md"
    bare.write_text("# Bare\n")
    vs.update_markdown([], saved, bare)
    assert "## Whole runs against LIGGGHTS 3.8" in bare.read_text() and vs.END in bare.read_text()


def test_render_only_and_no_render_exclude_each_other(capsys):
    with pytest.raises(SystemExit):
        vs.main(["--render-only", "--no-render"])
    assert "--render-only and --no-render exclude each other" in capsys.readouterr().err


def sleeper(seconds: float, code: int = 0):
    """A Looper start function: a process that sleeps, then exits with `code`."""
    import subprocess
    import sys
    return lambda k: subprocess.Popen([sys.executable, "-c", f"import time, sys; time.sleep({seconds}); sys.exit({code})"],
                                      start_new_session=True)


def test_co_run_repeats_the_faster_code_until_the_slower_has_finished(tmp_path):
    """A 0.2 s code beside a 2 s one: the fast one finishes several runs (at least 3 in 2 s,
    allowing up to 0.45 s a run for Python's start-up and polling on a loaded machine), the slow
    one exactly one; the fast run still going at the end is killed and not counted, so no process
    is left and every counted run lasted its full time; the fast ones' counted runs cover more
    than half of the slow run (all but the killed last one and the relaunch gaps)."""
    import os
    finished = []
    fast = vs.Looper("liggghts", sleeper(0.2), lambda k, p, wall: finished.append(p) or dict(code="liggghts", run=k, psps=1.0))
    slow = vs.Looper("drummix", sleeper(2.0), lambda k, p, wall: dict(code="drummix", run=k, psps=1.0))
    rows = vs.co_run([fast, slow], poll=0.05)
    assert len(slow.done) == 1 and len(fast.done) >= 3, rows
    assert all(r["ended"] - r["started"] >= 0.2 for r in rows)
    assert [r["run"] for r in fast.done] == list(range(len(fast.done)))
    for p in finished:
        assert p.returncode == 0
        with pytest.raises(ProcessLookupError):
            os.killpg(p.pid, 0)  # the group is gone
    assert 0.5 < vs.coverage(rows) <= 1.0


def test_co_run_stops_both_codes_when_one_fails():
    """A run that fails names its code and the run; the other code's run is killed at once."""
    import time
    t0 = time.time()
    bad = vs.Looper("liggghts", sleeper(0.1, code=3), lambda k, p, wall: {})
    long = vs.Looper("drummix", sleeper(30), lambda k, p, wall: {})
    with pytest.raises(RuntimeError, match="liggghts: run 0 failed \\(exit 3\\)"):
        vs.co_run([bad, long], poll=0.05)
    assert time.time() - t0 < 10


def test_coverage_and_rounds_of_several_runs_by_hand():
    """The slow run spans 0-10 s; the fast code's counted runs 0-4 and 4.5-8.5: 8 of 10 s covered.
    A round with two LIGGGHTS runs (2.0 and 3.0) counts their mean, 2.5, against ours 1.0: 0.4."""
    rows = [dict(code="drummix", started=0.0, ended=10.0), dict(code="liggghts", started=0.0, ended=4.0),
            dict(code="liggghts", started=4.5, ended=8.5)]
    assert vs.coverage(rows) == pytest.approx(0.8)
    rates = [dict(code="drummix", round=0, psps=1.0), dict(code="liggghts", round=0, psps=2.0),
             dict(code="liggghts", round=0, psps=3.0)]
    s = vs.summarise(rates, None)
    assert s["ratio"]["per_round"] == pytest.approx([0.4]) and s["liggghts"]["median"] == pytest.approx(2.5)
    assert vs.how_text(dict(concurrent=True, rows=[dict(coverage=0.8), dict(coverage=0.9)])) == "at once on one CPU (covered ≥ 80%)"
    assert vs.how_text(dict(rows=[])) == "in turn"
    # kept apart from the in-turn results of the same setting
    assert vs.result_name(1, {}, 1, concurrent=True) == "liggghts-1-concurrent.json" and vs.result_name(1, {}) == "liggghts-1.json"
    # a shorter series (e.g. the scaling one at 2 s) is kept apart from the 10 s result
    assert vs.result_name(1, {}, 1, duration=2.0) == "liggghts-1-2s.json" and vs.result_name(2, {}, 16, duration=2.0) == "liggghts-2-x16-2s.json"


@pytest.mark.parametrize("argv,message", [
    (["--concurrent", "--threads", "1,2"], "--concurrent with --threads 1,2 (allowed: --threads 1: two codes share one CPU)"),
    (["--concurrent", "--collider-option", "maxSweepFactor=3", "--also-default"],
     "--concurrent and --also-default exclude each other")])
def test_concurrent_refuses_what_one_cpu_cannot_share(capsys, argv, message):
    with pytest.raises(SystemExit):
        vs.main(argv + ["--no-render"])
    assert message in capsys.readouterr().err


def test_out_keeps_trial_results_away_from_the_committed_ones(monkeypatch, tmp_path):
    """--out DIR (faked runs: no code is started; the committed folder is a stand-in, so a
    regression cannot touch results/): the result JSON goes to DIR, nothing to the committed
    folder, and benchmarks.md is not rendered; without --out both happen; --render-only with
    another --out is refused by name."""
    def fake_ours(work, threads, duration, options, factor):
        bed = tmp_path / "bed.npz"
        bed.write_bytes(b"")
        return dict(code="drummix", collider_options=dict(options or {}), threads=threads, psps=1.0, dt=1e-5, bed=str(bed))

    committed = tmp_path / "committed"
    rendered = []
    monkeypatch.setattr(vs, "OUT", committed)
    monkeypatch.setattr(vs, "ensure_liggghts", lambda: None)
    monkeypatch.setattr(vs, "run_ours", fake_ours)
    monkeypatch.setattr(vs, "run_liggghts", lambda *a, **k: dict(code="liggghts", threads=1, psps=2.0))
    monkeypatch.setattr(vs, "update_markdown", lambda results, folder, md: rendered.append(folder))
    out = tmp_path / "trial"
    argv = ["--duration", "0.1", "--rounds", "1", "--threads", "1", "--work", str(tmp_path / "work")]
    assert vs.main(argv + ["--out", str(out)]) == 0
    assert json.loads((out / "liggghts-1-0.1s.json").read_text())["summary"]["ratio"]["median"] == pytest.approx(0.5)
    assert not committed.exists() and rendered == []
    assert vs.main(argv) == 0
    assert (committed / "liggghts-1-0.1s.json").exists() and rendered == [committed]


def test_render_only_refuses_another_out(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(vs, "update_markdown", lambda *a: pytest.fail("rendered"))
    with pytest.raises(SystemExit):
        vs.main(["--render-only", "--out", str(tmp_path)])
    assert "--render-only renders results/benchmarks.md from results/bench only" in capsys.readouterr().err


def test_loop_counters_along_a_tiny_run(tmp_path):
    """bench/loop_counters.py on a tiny baffled drum (300 particles, 3 rows of 0.05 s): one row
    per interval at the right times; the collider ran and the loop rebuilt its lists in each;
    every real contact (sphere and facet) was computed in the fused pass (the drum scene's law
    and functors are all fusable); its provenance names the command and commit; a bad --every or collider option is refused by
    name, without a traceback."""
    out = tmp_path / "c.csv"
    tiny = ["--particles", "300", "--radius", "0.07", "--length", "0.03", "--duration", "0.15", "--baffle-ratio", "0.5"]
    r = run_yade_script(REPO / "bench" / "loop_counters.py", "--every", "0.05", "--csv", str(out), *tiny)
    assert r.returncode == 0, r.stderr[-2000:]
    import csv
    rows = list(csv.DictReader(out.open()))
    assert [round(float(x["time"]), 2) for x in rows] == [0.05, 0.1, 0.15]
    for x in rows:
        assert int(x["collider_runs"]) >= 1 and int(x["rebuilds"]) >= 1
        assert int(x["fused_last_step"]) == int(x["real_sphere"]) + int(x["real_facet"]) > 0
        assert float(x["particle_steps_per_second"]) > 0
    prov = json.loads((tmp_path / "c.provenance.json").read_text())
    assert prov["command"].startswith("bench/loop_counters.py --every 0.05") and prov["commit"] and prov["dt"] > 0
    bad = run_yade_script(REPO / "bench" / "loop_counters.py", "--every", "0", "--csv", str(out), *tiny)
    assert bad.returncode != 0 and "--every 0.0 (allowed: > 0 s)" in bad.stderr
    bad = run_yade_script(REPO / "bench" / "loop_counters.py", "--csv", str(out), *tiny, "--collider-option", "nosuch=1")
    assert bad.returncode != 0 and "nosuch" in bad.stderr and "Traceback" not in bad.stderr


def test_reorder_bodies_renumbers_the_spheres_and_nothing_else(tiny_drum, tmp_path):
    """bench/reorder_bodies.py on the tiny drum: each order keeps the spheres' set of ids and
    their radii and positions (the same bodies), the facets untouched; in spatial order
    consecutive ids lie closer (median distance below half the shuffled order's), and the scene
    runs on with its contacts made again. An unknown order is refused by name."""
    probe = tmp_path / "probe.py"
    probe.write_text("""
import json, sys
from yade import O
O.load(sys.argv[1])
sp = [b for b in O.bodies if b and type(b.shape).__name__ == "Sphere"]
gaps = sorted((sp[k].state.pos - sp[k + 1].state.pos).norm() for k in range(len(sp) - 1))
fac = [(b.id, tuple(b.state.pos)) for b in O.bodies if b and type(b.shape).__name__ == "Facet"]
seen = dict(ids=[b.id for b in sp], spheres=sorted((b.shape.radius, *b.state.pos) for b in sp), facets=fac,
            median_gap=gaps[len(gaps) // 2])
O.run(20, True)
json.dump(dict(seen, real=O.interactions.countReal()), open(sys.argv[2], "w"))
""")
    assert run_yade_script(probe, str(tiny_drum), str(tmp_path / "input.json")).returncode == 0
    seen = {"input": json.loads((tmp_path / "input.json").read_text())}
    for order in ("same", "spatial", "random"):
        out = tmp_path / f"{order}.yade"
        proc = run_yade_script(REPO / "bench" / "reorder_bodies.py", str(tiny_drum), str(out), order)
        assert proc.returncode == 0 and out.exists(), proc.stderr[-2000:]
        assert run_yade_script(probe, str(out), str(tmp_path / f"{order}.json")).returncode == 0
        seen[order] = json.loads((tmp_path / f"{order}.json").read_text())
    for order in ("same", "spatial", "random"):
        assert seen[order]["ids"] == seen["input"]["ids"] and seen[order]["spheres"] == seen["input"]["spheres"]
        assert seen[order]["facets"] == seen["input"]["facets"] and seen[order]["real"] > 100
    assert seen["spatial"]["median_gap"] < 0.5 * seen["random"]["median_gap"]
    proc = run_yade_script(REPO / "bench" / "reorder_bodies.py", str(tiny_drum), str(tmp_path / "x.yade"), "sorted")
    assert proc.returncode != 0 and "ORDER = 'sorted' (allowed: spatial, random, same)" in proc.stdout + proc.stderr


_order_spec = importlib.util.spec_from_file_location("order_cost", REPO / "bench" / "order_cost.py")
order_cost = importlib.util.module_from_spec(_order_spec)
_order_spec.loader.exec_module(order_cost)


def test_order_cost_end_to_end(tiny_drum, tmp_path, monkeypatch):
    """bench/order_cost.py on the tiny drum, one round: a rate for each order and the median
    ratios from them; with --cache-sim each order's state counted with the cache simulation
    (callgrind itself stood in for here: count_vs_liggghts' test runs it), per step."""
    calls = []

    def count(state, steps, warmup, work, sim):
        calls.append((Path(state).name, steps, sim))
        return dict(code="drummix", steps=steps, instructions=6000, D1_misses=600, L2_misses=60, mispredicted_branches=6, top=[])

    monkeypatch.setattr(order_cost.cv, "count_ours", count)
    out = tmp_path / "order.json"
    assert order_cost.main(["--state", str(tiny_drum), "--steps", "100", "--warmup", "2", "--rounds", "1", "--cache-sim",
                            "--cpu", "0", "--out", str(out)]) == 0
    r = json.loads(out.read_text())
    (w,) = r["windows"]
    assert all(w[o] > 0 for o in order_cost.ORDERS)
    assert r["median_ratios"]["spatial"] == pytest.approx(w["spatial"] / w["same"])
    assert calls == [(f"{o}.yade", order_cost.COUNTED, order_cost.cv.CACHE_SIM) for o in order_cost.ORDERS]
    assert r["per_step"]["spatial"] == dict(instructions=100, D1_misses=10, L2_misses=1, mispredicted_branches=0.1)


@pytest.mark.parametrize("flag,value", [("--steps", "5"), ("--warmup", "0"), ("--rounds", "0")])
def test_order_cost_refuses_bad_counts(flag, value, capsys, tmp_path):
    with pytest.raises(SystemExit):
        order_cost.main(["--state", str(tmp_path / "none.yade"), flag, value])
    assert f"{flag} {value}: at least" in capsys.readouterr().err


def test_liggghts_gets_its_own_skin_whatever_our_verlet_dist(tmp_path, monkeypatch):
    """The benchmark's LIGGGHTS deck has `neighbor` at liggghts.SKIN_DIAMETERS particle diameters
    (its fastest on whole runs), not twice our verletDist: a --collider-option verletDist changes
    our runs only, and each LIGGGHTS row records the skin it ran with."""
    import numpy as np
    from drummix import liggghts as L
    from drummix.presets import paper_preset
    d = paper_preset().particle_diameter
    xs = (np.arange(3) - 1) * 1.05 * d
    x, y, z = np.meshgrid(xs, [0.015, 0.045], -0.18 + np.arange(3) * 1.05 * d, indexing="ij")
    bed = tmp_path / "bed.npz"
    np.savez(bed, x=x.ravel(), y=y.ravel(), z=z.ravel())
    mesh = REPO / "meshes" / "periodic" / "drum_R200_L60_nb4_lb0.500.stl"
    deck, n = vs.liggghts_deck(tmp_path / "lig", mesh, 0.01, 1e-4, bed, L.SKIN_DIAMETERS * d)
    lines = [ln for ln in deck.read_text().splitlines() if ln.startswith("neighbor ")]
    assert n == 18 and len(lines) == 1 and float(lines[0].split()[1]) == pytest.approx(L.SKIN_DIAMETERS * d), lines
    assert L.SKIN_DIAMETERS == 0.375  # the measured best (scripts/drummix/liggghts.py); change both together
    # main() takes the skin from the constant, never from our options: what it hands the LIGGGHTS
    # run when ours ran with a verletDist option (both runs faked; the LIGGGHTS one stops main).
    seen = []

    def fake_liggghts(work, procs, duration, dt, bed, skin, factor=1):
        seen.append(skin)
        raise RuntimeError("stop")

    monkeypatch.setattr(vs, "ensure_liggghts", lambda: None)
    monkeypatch.setattr(vs, "run_ours", lambda *a, **k: dict(bed=str(bed), dt=1e-4, code="drummix"))
    monkeypatch.setattr(vs, "run_liggghts", fake_liggghts)
    with pytest.raises(RuntimeError, match="stop"):
        vs.main(["--threads", "1", "--rounds", "1", "--duration", "0.1", "--work", str(tmp_path / "w"), "--out", str(tmp_path / "o"),
                 "--no-render", "--collider-option", "verletDist=0.01"])
    assert seen == [pytest.approx(L.SKIN_DIAMETERS * d)], seen
    t = L.Timing(loop_seconds=1.0, wall_seconds=1.1, procs=1, steps=10, atoms=18)
    assert vs.liggghts_result(t, 18, 1e-4, 0.5e-3)["skin"] == 0.5e-3
