#!/usr/bin/python3
"""Two builds of drummix side by side on windows of saved scenes: a change's speed measured
against the build before it. Not a test. Each build is a set-up clone (its bin/yade); each
window loads a saved scene (a campaign checkpoint, `O.save` output), takes --warmup steps, then
times --steps steps on one thread. Rounds interleave the builds (A B, B A, A B, ...) so that
both see the same hours of a VM whose speed drifts; the figure that counts is the ratio B / A
within a round, reported as the median over rounds (and its range). The two builds must agree
on the trajectory to the last bit (a digest of every body's position, velocity, spin and
orientation at the window's end) unless --allow-differences.

    /usr/bin/python3 bench/ab_builds.py --a ../before --b . --state s1.yade.bz2 [--state ...]
        [--steps 3000] [--warmup 200] [--rounds 6] [--out results/bench/ab-NAME.json]
    /usr/bin/python3 bench/ab_builds.py --a . --b . --b-set GridCollider.maxSweepFactor=4 --state ... --allow-differences
    /usr/bin/python3 bench/ab_builds.py --a ../before --b . --state s1.yade.bz2 --concurrent 20
    /usr/bin/python3 bench/ab_builds.py --a ../before --b . --state s1.yade.bz2 --threads 2 --rounds 8

With --concurrent the two windows of a round run at the same time on one CPU, for the same wall
time from a common start: the scheduler interleaves them in slices of milliseconds, so a drift of
the VM's speed hits both alike. Here one build against itself then ran 0.98-1.01 (4 rounds),
where sequential windows of one build differ by up to 1.8x and windows on two CPUs at once by
0.79-1.49 (each virtual CPU drifts on its own). Two CPUs are still needed: rounds alternate.

Run it on an idle machine (no campaign beside it).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))

from drummix.recorder import atomic_write_json, cpu_model, provenance  # noqa: E402


def commit_of(clone: Path) -> str:
    out = subprocess.run(["git", "-C", str(clone), "rev-parse", "HEAD"], capture_output=True, text=True)
    return out.stdout.strip() or "unknown"


def window(build: Path, state: Path, steps: int, warmup: int, settings: list[str] | None = None, cpu: int | None = None,
           threads: int = 1) -> dict:
    """One window.py run by `build`'s bin/yade on `threads` threads (pinned to `cpu` if given): its JSON line."""
    cmd = [str(build / "bin" / "yade"), "-n", "-j", str(threads), "-x", str(REPO / "bench" / "window.py"), str(state), str(steps),
           str(warmup), *(settings or [])]
    if cpu is not None:
        cmd = ["taskset", "-c", str(cpu), *cmd]
    out = subprocess.run(cmd, capture_output=True, text=True)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    if out.returncode != 0 or not lines:
        raise RuntimeError(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr[-2000:]}")
    return json.loads(lines[-1])


def concurrent_pair(sides: list[tuple[Path, list[str]]], state: Path, seconds: float, warmup: int, cpus: tuple[int, int],
                    work: Path) -> list[dict]:
    """Two windows at the same time (sides in launch order), pinned with taskset to cpus, timed
    from a common start (a barrier file after both warm-ups) for `seconds` of wall time each. On
    one CPU the kernel's scheduler gives the two equal shares in slices of milliseconds, so both
    see the same seconds of a VM whose speed drifts; each one's steps then measure its speed."""
    barrier = work / f"ab-go-{os.getpid()}"
    barrier.unlink(missing_ok=True)
    procs = []
    try:
        for (build, settings), cpu in zip(sides, cpus):
            cmd = ["taskset", "-c", str(cpu), str(build / "bin" / "yade"), "-n", "-j", "1", "-x", str(REPO / "bench" / "window.py"),
                   str(state), "50", str(warmup), *settings, f"--barrier={barrier}", f"--seconds={seconds:g}"]
            err = tempfile.TemporaryFile(mode="w+")  # a pipe could fill and block the process
            procs.append((cmd, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True), err))
        for cmd, p, err in procs:
            if not any(line.strip() == "ready" for line in p.stdout):
                p.wait()
                err.seek(0)
                raise RuntimeError(f"{' '.join(cmd)} failed before its window ({p.returncode}):\n{err.read()[-2000:]}")
        barrier.touch()
        out = []
        for cmd, p, err in procs:
            rest = p.stdout.read()
            p.wait()
            lines = [ln for ln in rest.splitlines() if ln.startswith("{")]
            if p.returncode != 0 or not lines:
                err.seek(0)
                raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{err.read()[-2000:]}")
            out.append(json.loads(lines[-1]))
        return out
    finally:
        for _, p, err in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
            err.close()
        barrier.unlink(missing_ok=True)


def summarize(rows: list[dict], checks: list[dict] | None = None) -> dict[str, dict]:
    """Per state: each build's best and median particle-steps/s, the same-round ratios b / a
    (median, min, max) and whether every window of the two builds ended on the same digest (of the
    separate fixed-length check windows when given: timed windows of a fixed duration end at
    different steps)."""
    out: dict[str, dict] = {}
    for state in dict.fromkeys(r["state"] for r in rows):
        mine = [r for r in rows if r["state"] == state]
        rate = {b: [r["particle_steps_per_second"] for r in mine if r["build"] == b] for b in ("a", "b")}
        by_round = {(r["round"], r["build"]): r["particle_steps_per_second"] for r in mine}
        ratios = [by_round[(k, "b")] / by_round[(k, "a")] for k in sorted({r["round"] for r in mine})
                  if (k, "a") in by_round and (k, "b") in by_round]
        out[state] = dict(
            a_best=max(rate["a"]), a_median=statistics.median(rate["a"]),
            b_best=max(rate["b"]), b_median=statistics.median(rate["b"]),
            ratio_median=statistics.median(ratios), ratio_min=min(ratios), ratio_max=max(ratios), rounds=len(ratios),
            same_trajectory=len({r["digest"] for r in (mine if checks is None else [c for c in checks if c["state"] == state])}) == 1)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--a", type=Path, required=True, help="clone of the baseline build (with bin/yade)")
    ap.add_argument("--b", type=Path, default=REPO, help="clone of the build under test (default: this one)")
    ap.add_argument("--state", type=Path, action="append", required=True, help="saved scene (repeatable)")
    ap.add_argument("--steps", type=int, default=3000, help="timed steps per window (default 3000)")
    ap.add_argument("--warmup", type=int, default=200, help="steps before the timed window (default 200)")
    ap.add_argument("--rounds", type=int, default=6, help="interleaved rounds (default 6)")
    ap.add_argument("--threads", type=int, default=1,
                    help="threads of the timed windows (default 1; > 1: sequential rounds only, the trajectories "
                         "compared on separate one-thread windows, as the threads' force sums differ in the last bits)")
    ap.add_argument("--out", type=Path, help="JSON of every window and the summary")
    ap.add_argument("--allow-differences", action="store_true", help="do not fail when the trajectories differ")
    ap.add_argument("--concurrent", type=float, metavar="SECONDS",
                    help="run A's and B's windows at the same time on one CPU (the other one in the next round), each "
                         "for SECONDS of wall time from a common start, so that they share every drift of the machine's "
                         "speed; the trajectories are then compared on one sequential pair of --steps windows per state")
    for side in ("a", "b"):
        ap.add_argument(f"--{side}-set", action="append", default=[], metavar="CLASS.ATTR=VALUE",
                        help=f"set an engine attribute in {side.upper()}'s windows after the load (repeatable), e.g. "
                             "GridCollider.maxSweepFactor=4: two settings of one build (--a and --b the same clone)")
    args = ap.parse_args(argv)
    for name, value, ok in (("--steps", args.steps, args.steps > 0), ("--warmup", args.warmup, args.warmup >= 0),
                            ("--rounds", args.rounds, args.rounds > 0), ("--threads", args.threads, args.threads > 0)):
        if not ok:
            ap.error(f"{name} = {value}: must be {'> 0' if name != '--warmup' else '>= 0'}")
    for build in (args.a, args.b):
        if not (build / "bin" / "yade").exists():
            ap.error(f"{build}: no bin/yade (not a drummix clone)")
    for s in args.state:
        if not s.is_file():
            ap.error(f"--state {s}: no such file")
    for opt, settings in (("--a-set", args.a_set), ("--b-set", args.b_set)):
        for x in settings:
            name, eq, _ = x.partition("=")
            if not eq or name.count(".") != 1 or not all(name.split(".")):
                ap.error(f"{opt} {x!r}: expected CLASS.ATTR=VALUE")
    if args.concurrent is not None and not (0 < args.concurrent < float("inf")):
        ap.error(f"--concurrent = {args.concurrent}: must be > 0 s and finite")
    if args.concurrent is not None and args.threads != 1:
        ap.error(f"--threads {args.threads} with --concurrent: two windows of several threads would share one CPU")
    if args.concurrent is not None and (os.cpu_count() or 1) < 2:
        ap.error("--concurrent needs two CPUs")
    rows: list[dict] = []
    checks: list[dict] | None = None
    if args.concurrent is not None:
        checks = []
        for state in args.state:
            for label, build, settings in (("a", args.a, args.a_set), ("b", args.b, args.b_set)):
                checks.append(dict(window(build, state, args.steps, args.warmup, settings), build=label))
        with tempfile.TemporaryDirectory() as work:
            for k in range(args.rounds):
                for state in args.state:
                    # Both on one CPU (the other CPU in the next round), launched A first in even
                    # rounds and B first in odd ones.
                    cpu = k % 2
                    sides = [("a", args.a, args.a_set), ("b", args.b, args.b_set)][:: 1 if k % 2 == 0 else -1]
                    out = concurrent_pair([(build, settings) for _, build, settings in sides], state, args.concurrent, args.warmup,
                                          (cpu, cpu), Path(work))
                    pair = [r for _, r in sorted(zip([label for label, _, _ in sides], out))]
                    for label, r in zip(("a", "b"), pair):
                        r.update(round=k, build=label, cpu=cpu)
                        rows.append(r)
                    print(f"round {k + 1}/{args.rounds} {state.name} (together): a {pair[0]['particle_steps_per_second']:.3g}, "
                          f"b {pair[1]['particle_steps_per_second']:.3g} p-steps/s", flush=True)
    else:
        if args.threads > 1:
            checks = [dict(window(build, state, args.steps, args.warmup, settings), build=label)
                      for state in args.state for label, build, settings in (("a", args.a, args.a_set), ("b", args.b, args.b_set))]
        for k in range(args.rounds):
            for state in args.state:
                # A then B in even rounds, B then A in odd ones: neither always runs first.
                pair = (("a", args.a, args.a_set), ("b", args.b, args.b_set))
                for label, build, settings in (pair if k % 2 == 0 else pair[::-1]):
                    r = window(build, state, args.steps, args.warmup, settings, threads=args.threads)
                    r.update(round=k, build=label, threads=args.threads)
                    rows.append(r)
                    print(f"round {k + 1}/{args.rounds} {state.name} {label}: {r['particle_steps_per_second']:.3g} p-steps/s",
                          flush=True)
    summary = summarize(rows, checks)
    for state, s in summary.items():
        print(f"{Path(state).name}: b / a same-round median {s['ratio_median']:.2f} (range {s['ratio_min']:.2f}-"
              f"{s['ratio_max']:.2f}, {s['rounds']} rounds); a {s['a_median']:.3g}, b {s['b_median']:.3g} p-steps/s (median); "
              f"same trajectory: {s['same_trajectory']}")
    if args.out:
        atomic_write_json(args.out, dict(provenance(sys.argv), machine=cpu_model(), a=str(args.a), b=str(args.b),
                                         a_commit=commit_of(args.a), b_commit=commit_of(args.b), a_set=args.a_set, b_set=args.b_set,
                                         steps=args.steps, warmup=args.warmup, concurrent=args.concurrent, threads=args.threads, windows=rows,
                                         checks=checks, summary=summary))
    if not args.allow_differences and not all(s["same_trajectory"] for s in summary.values()):
        print("the builds' trajectories differ", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
