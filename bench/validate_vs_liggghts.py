#!/usr/bin/python3
"""Cross-code validation (not a test): the same drum cases to t_R in drummix (relative rolling
model = LIGGGHTS' cdt) and LIGGGHTS 3.8, from the same settled beds, several seeds each; writes
results/validation.md, results/validation.json and results/validation_curves.png.

    /usr/bin/python3 bench/validate_vs_liggghts.py [--seeds 3] [--cap 60] [--jobs 2]

Each drummix run stops once Lacey >= 0.9 has held for 2 s (cap --cap); LIGGGHTS then turns the
bed that run started from for as long as the drummix run lasted plus --extra seconds (capped),
and its Lacey index is computed from its position dumps with drummix's own indices
(drummix.liggghts.bed_series). Jobs of the two codes run --jobs at a time, one thread each.

Runs are kept in --work (outside the repository; a run killed with the session continues from
its checkpoint, a LIGGGHTS run starts again). With --publish DIR (e.g. results/validation) each
finished pair's light results (our params, summary and time series, LIGGGHTS' deck and series:
kilobytes) are copied to DIR/runs/<run>/ as it finishes, and with --git-commit committed on their
own, so that a lost machine loses no finished pair: a later call skips what DIR holds.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import numpy as np  # noqa: E402

from drummix import liggghts, postprocess, stats  # noqa: E402
from drummix.geometry import paper_variant_name  # noqa: E402
from drummix.mixing import mixing_time  # noqa: E402
from drummix.presets import paper_preset  # noqa: E402
from drummix.recorder import atomic_write_bytes, atomic_write_json, provenance, read_rows, replace_section  # noqa: E402

CASES = [(1500.0, 0, 0.0), (4500.0, 4, 0.25), (4500.0, 4, 0.75)]  # (k [J/m^3], baffles, L_b/R)
THRESHOLD = 0.9


def name(k: float, nb: int, lb: float, seed: int) -> str:
    return f"k{k:g}_nb{nb}_lb{lb:.3f}_s{seed}"


def run_ours(work: Path, k: float, nb: int, lb: float, seed: int, cap: float) -> Path:
    out = work / ("ours-" + name(k, nb, lb, seed))
    if (out / "summary.json").exists():
        return out
    mesh = REPO / "meshes" / "periodic" / paper_variant_name(nb, lb)
    cmd = [str(REPO / "bin" / "drummix"), "run", "--out", str(out), "--cohesion", str(k), "--baffles", str(nb),
           "--baffle-ratio", str(lb), "--seed", str(seed), "--rolling-model", "relative", "--mesh", str(mesh),
           "--duration", str(cap), "--stop-when-mixed", "2", "--threshold", str(THRESHOLD), "--vtk-interval", "0",
           "--checkpoint-interval", "2", "--quiet"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=dict(os.environ, DRUMMIX_THREADS="1", OMP_NUM_THREADS="1"))
    return out


def run_theirs(work: Path, ours: Path, k: float, nb: int, lb: float, seed: int, duration: float) -> Path:
    d = work / ("liggghts-" + name(k, nb, lb, seed))
    if (d / "series.json").exists():
        return d
    shutil.rmtree(d, ignore_errors=True)
    (d / "dumps").mkdir(parents=True)
    s = json.loads((ours / "summary.json").read_text())
    preset = paper_preset(k, rolling_model="relative", baffle_count=nb, baffle_ratio=lb, seed=seed)
    bed = dict(np.load(ours / "states" / "state_00000.npz"))
    liggghts.write_data(d / "bed.data", bed, preset, margin=0.05)
    liggghts.write_ascii_stl(REPO / "meshes" / "periodic" / paper_variant_name(nb, lb), d / "drum.stl")
    deck = liggghts.Deck(duration=duration, dt=s["dt"], skin=liggghts.VALIDATION_SKIN_DIAMETERS * preset.particle_diameter, record_interval=0.1)
    liggghts.check_same_scene(preset, deck)
    (d / "drum.in").write_text(liggghts.input_deck(preset, deck, d / "bed.data", d / "drum.stl", d / "dumps"))
    timing = liggghts.run(d / "drum.in", 1, log=d / "log.lammps")
    rows = liggghts.bed_series(d / "dumps", s["dt"], bed["color"], preset)
    atomic_write_json(d / "series.json", dict(rows=rows, duration=duration, psps=timing.particle_steps_per_second))
    shutil.rmtree(d / "dumps")  # heavy; the series keeps what the comparison needs
    return d


OURS_FILES = ("params.json", "timeseries.csv", "summary.json")  # summary last: a cut copy is not a finished one
THEIRS_FILES = ("drum.in", "series.json")
_PUBLISH_LOCK = threading.Lock()  # two jobs finishing at once: one copy and commit at a time


def published(pub: Path | None, run: str) -> tuple[Path, Path] | None:
    """The published copies (ours, theirs) of a finished pair, or None."""
    if pub is None:
        return None
    d = pub / "runs" / run
    ours, theirs = d / "drummix", d / "liggghts"
    return (ours, theirs) if (ours / "summary.json").exists() and (theirs / "series.json").exists() else None


def publish_pair(pub: Path, run: str, ours: Path, theirs: Path, git_commit: bool) -> tuple[Path, Path]:
    """Copy a finished pair's light files to pub/runs/<run>/ (the folder renamed into place last:
    complete when seen); with git_commit, commit exactly it."""
    from drummix.campaign import commit_path
    d = pub / "runs" / run
    with _PUBLISH_LOCK:
        tmp = d.with_name(".part-" + run)
        shutil.rmtree(tmp, ignore_errors=True)
        for src, dst, files in ((ours, tmp / "drummix", OURS_FILES), (theirs, tmp / "liggghts", THEIRS_FILES)):
            dst.mkdir(parents=True)
            for f in files:
                shutil.copyfile(src / f, dst / f)
        shutil.rmtree(d, ignore_errors=True)
        os.replace(tmp, d)
        if git_commit:
            s = json.loads((ours / "summary.json").read_text())
            commit_path(d, f"validation: run {run} (drummix at {s['commit'][:7]})")
    return d / "drummix", d / "liggghts"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="validate_vs_liggghts.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="packings per case (default 3)")
    ap.add_argument("--cap", type=float, default=60.0, help="time cap of a run [s] (default 60)")
    ap.add_argument("--extra", type=float, default=5.0, help="LIGGGHTS runs this much longer than drummix's run [s] (default 5)")
    ap.add_argument("--jobs", type=int, default=2, help="simultaneous one-thread jobs (default 2)")
    ap.add_argument("--work", type=Path, default=Path(os.environ.get("DRUMMIX_CACHE", Path.home() / ".cache" / "drummix")) / "validation")
    ap.add_argument("--publish", type=Path, default=None,
                    help="copy each finished pair's light results to DIR/runs/ (e.g. results/validation); later calls skip them")
    ap.add_argument("--git-commit", action="store_true", help="with --publish: commit each published pair on its own")
    ap.add_argument("--results", type=Path, default=REPO / "results",
                    help="where validation.md, validation.json and validation_curves.png go (default results/)")
    a = ap.parse_args(argv)
    for flag, v, ok in (("--seeds", a.seeds, a.seeds >= 1), ("--cap", a.cap, 0 < a.cap < float("inf")),
                        ("--extra", a.extra, a.extra >= 0), ("--jobs", a.jobs, a.jobs >= 1)):
        if not ok:
            ap.error(f"{flag} {v} (allowed: {'>= 1' if flag in ('--seeds', '--jobs') else '> 0, finite' if flag == '--cap' else '>= 0'})")
    if a.git_commit and a.publish is None:
        ap.error("--git-commit needs --publish DIR")
    a.work = a.work / f"cap{a.cap:g}_extra{a.extra:g}"  # runs cached per setting that changes them
    a.work.mkdir(parents=True, exist_ok=True)
    runs = [(k, nb, lb, s) for (k, nb, lb) in CASES for s in range(1, a.seeds + 1)]
    if liggghts.available() is None and not all(published(a.publish, name(*r)) for r in runs):
        sys.exit("validate_vs_liggghts: liggghts not installed (apt-get install --no-install-recommends liggghts)")

    def both(r):
        k, nb, lb, s = r
        done = published(a.publish, name(*r))
        if done:
            print(f"published already: {name(*r)}", flush=True)
            return done
        ours = run_ours(a.work, k, nb, lb, s, a.cap)
        t_end = float(read_rows(ours / "timeseries.csv")[-1]["time"])
        theirs = run_theirs(a.work, ours, k, nb, lb, s, min(a.cap, t_end + a.extra))
        if a.publish is not None:
            ours, theirs = publish_pair(a.publish, name(*r), ours, theirs, a.git_commit)
        print(f"done {name(*r)} ({runs.index(r) + 1} of {len(runs)})", flush=True)
        return ours, theirs

    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        done = list(pool.map(both, runs))
    report(a, runs, done)
    return 0


BED_FIELDS = (("angle_of_repose", "angle of repose [°]"), ("active_speed", "active-layer speed [m/s]"),
              ("active_thickness", "active-layer thickness [m]"))  # (of postprocess.FLOW_COLUMNS, in the table's order)
BED_FROM = 1.0  # [s] the bed's state is averaged from here (the first second is the start-up of the turning bed)


def bed_state(rows: list[dict], t_end: float) -> dict[str, float]:
    """Means of the bed's state (BED_FIELDS) over the records from BED_FROM to t_end [s], and the
    fewest particles of any record (LIGGGHTS loses atoms that leave its domain)."""
    if not any(BED_FROM <= float(r["time"]) <= t_end for r in rows):
        raise ValueError(f"no record between {BED_FROM:g} s and {t_end:g} s (a run shorter than {BED_FROM:g} s?)")
    out = {f: (float("nan") if m is None else m) for f, m in postprocess.flow_means(rows, BED_FROM, t_end).items()}
    out["particles"] = min(int(float(r["particles"])) for r in rows)
    return out


def report(a, runs, done) -> None:
    from drummix import plots
    plt = plots.pyplot()
    table, beds, out = [], [], {}
    # Top: M(t) of every run of both codes; below: their dynamic angle of repose (what the beds' flow shares).
    fig, axes = plt.subplots(2, len(CASES), figsize=(4.2 * len(CASES), 6.4), squeeze=False, sharey="row", sharex="col")
    for ci, (k, nb, lb) in enumerate(CASES):
        ax = axes[0][ci]
        t_ours, t_theirs, caps_ours, caps_theirs, bed_ours, bed_theirs, speed = [], [], [], [], [], [], []
        for (r, (ours, theirs)) in zip(runs, done):
            if r[:3] != (k, nb, lb):
                continue
            o = read_rows(ours / "timeseries.csv")
            to, mo = [float(x["time"]) for x in o], [float(x["lacey"]) for x in o]
            series = json.loads((theirs / "series.json").read_text())
            th = series["rows"]
            tt, mt = [x["time"] for x in th], [x["lacey"] for x in th]
            t_ours.append(mixing_time(to, mo, THRESHOLD))
            t_theirs.append(mixing_time(tt, mt, THRESHOLD))
            caps_ours.append(to[-1])  # a run not mixed is censored at its own end
            caps_theirs.append(series["duration"])
            # The beds over the time both codes turned them (LIGGGHTS runs --extra longer).
            common = min(to[-1], tt[-1])
            bed_ours.append(bed_state(o, common))
            bed_theirs.append(bed_state(th, common))
            s_ours = json.loads((ours / "summary.json").read_text()).get("particle_steps_per_second")
            speed.append((s_ours, series.get("psps")))
            ax.plot(to, mo, color="tab:blue", lw=1, label="drummix" if r[3] == 1 else None)
            ax.plot(tt, mt, color="tab:orange", lw=1, label="LIGGGHTS 3.8" if r[3] == 1 else None)
            axes[1][ci].plot(to, [float(x["angle_of_repose"]) for x in o], color="tab:blue", lw=0.8)
            axes[1][ci].plot(tt, [float(x["angle_of_repose"]) for x in th], color="tab:orange", lw=0.8)
        eo, et = stats.censored_interval(t_ours, caps_ours, resolution=0.1), stats.censored_interval(t_theirs, caps_theirs, resolution=0.1)
        # Both codes start each seed from the same bed: the difference is paired by seed.
        pairs = [o - t for o, t in zip(t_ours, t_theirs) if o is not None and t is not None]
        d = stats.t_interval(pairs, resolution=0.1 * 2 ** 0.5)  # two record times: twice the variance
        diff = (d.text() if pairs else "—") + (f" ({len(t_ours) - len(pairs)} seed(s) not mixed: left out)" if len(pairs) < len(t_ours) else "")
        table.append(f"| {k:g} | {nb} × {lb:g} | {eo.text()} | {et.text()} | {diff} | "
                     f"{', '.join('—' if v is None else f'{v:.1f}' for v in t_ours)} | "
                     f"{', '.join('—' if v is None else f'{v:.1f}' for v in t_theirs)} |")
        cells = []
        for f, _ in BED_FIELDS:
            eo_f = stats.t_interval([b[f] for b in bed_ours])
            et_f = stats.t_interval([b[f] for b in bed_theirs])
            dp = stats.t_interval([o[f] - t[f] for o, t in zip(bed_ours, bed_theirs)])
            digits = 1 if f == "angle_of_repose" else 3
            cells.append(f"{eo_f.mean:.{digits}f} / {et_f.mean:.{digits}f} ({dp.mean:+.{digits}f} [{dp.low:+.{digits}f}, {dp.high:+.{digits}f}])"
                         if len(bed_ours) > 1 else f"{eo_f.mean:.{digits}f} / {et_f.mean:.{digits}f}")
        lost = max(o["particles"] - t["particles"] for o, t in zip(bed_ours, bed_theirs))
        sp = [f"{o / t:.2f}" for o, t in speed if o and t]
        beds.append(f"| {k:g} | {nb} × {lb:g} | {' | '.join(cells)} | {lost} | {', '.join(sp) or '—'} |")
        out[f"k={k:g},nb={nb},lb={lb:g}"] = dict(drummix=t_ours, liggghts=t_theirs, paired_difference=pairs,
                                                  bed_drummix=bed_ours, bed_liggghts=bed_theirs, particle_steps_per_second=speed)
        ax.axhline(THRESHOLD, color="0.5", ls="--", lw=1)
        ax.set_title(f"k = {k:g} J/m$^3$, {nb} × $L_b/R$ = {lb:g}", fontsize=9)
        axes[1][ci].set_xlabel("time [s]")
        ax.grid(alpha=0.3)
        axes[1][ci].grid(alpha=0.3)
    axes[0][0].set_ylabel("Lacey index M [-]")
    axes[1][0].set_ylabel("angle of repose [°]")
    axes[0][0].legend(fontsize=8)
    a.results.mkdir(parents=True, exist_ok=True)
    plots.save(fig, a.results / "validation_curves.png")
    prov = dict(provenance([sys.argv[0], *sys.argv[1:]]), parameters={k: str(v) for k, v in vars(a).items()})
    atomic_write_json(a.results / "validation.json", dict(prov, t_mix=out))
    md = ["# drummix against LIGGGHTS 3.8: the same drums to t_R", "",
          f"Command: `{prov['command']}` at {prov['commit'][:7]}. Both codes start from the bed each drummix run "
          f"settled; relative rolling model (= cdt), same STL, dt and materials; t_R: Lacey >= {THRESHOLD} to the end "
          "of the run, both series computed with drummix's indices; intervals: 95 % over seeds.", "",
          "| k [J/m³] | baffles | drummix t_R | LIGGGHTS t_R | drummix − LIGGGHTS, paired by seed | drummix per seed [s] | LIGGGHTS per seed [s] |",
          "|---|---|---|---|---|---|---|", *table, "",
          f"The beds from {BED_FROM:g} s to the end of the shorter run of each pair, drummix / LIGGGHTS, mean over "
          "seeds (the paired difference, drummix − LIGGGHTS, with its 95 % interval); particles lost: the most "
          "LIGGGHTS lost in one run; speed: drummix's particle-steps/s over LIGGGHTS' per seed, each run on one "
          "core of its own (two jobs at a time), so a ratio only as steady as the machine:", "",
          "| k [J/m³] | baffles | " + " | ".join(label for _, label in BED_FIELDS) + " | particles lost | speed, drummix / LIGGGHTS |",
          "|---|---|" + "---|" * len(BED_FIELDS) + "---|---|", *beds, "",
          "![M(t) and the angle of repose of both codes](validation_curves.png)"]
    path = a.results / "validation.md"
    if path.exists():
        replace_section(path, "validation", "\n".join(md[2:]))  # the title and the reading around it are written by hand
    else:
        atomic_write_bytes(path, "\n".join([*md[:2], "<!-- validation: begin -->", *md[2:], "<!-- validation: end -->", ""]).encode())


if __name__ == "__main__":
    sys.exit(main())
