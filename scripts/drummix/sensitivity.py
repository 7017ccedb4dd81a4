"""How a campaign's mixing times and verdicts depend on the mixing index's own settings.

    bin/drummix campaign sensitivity campaigns/study.toml --dir ~/study \\
        --cell-size 0.014 --cell-size 0.021 --cell-size 0.028 --threshold 0.8 --threshold 0.9 \\
        --results results/study/sensitivity

For every finished run of the campaign folder that kept its particle states (`states/*.npz`, one
per record; heavy files, never committed) the Lacey index is recomputed at each cell size, and
t_R and t(M = 0.5) are read off at each threshold as the run's own recorder does
(drummix.mixing). A run stopped once its index had held above the sweep's threshold, at the
sweep's cell size, for `stop_when_mixed`; under another setting it counts as mixed only if it
held as long before the run ended (or the run reached the cap, as in the study); otherwise it
is not mixed by its end and censored there (its row's `cap`). Each setting's runs then go through
the study's estimates and verdicts (drummix.claims). A verdict that counts censored runs at
their end is marked: such a run's end is only a lower bound of its time, which leans the test
(an unmixed low cohesion towards "rises").

Writes sensitivity.csv (one row per run and setting), sensitivity.md (per setting: runs, those
not mixed by their end, t_R against the runs' own setting, every verdict; and the check that the
runs' own setting recomputed gives their recorded Lacey index and t_R) and
sensitivity.provenance.json.
"""
from __future__ import annotations

import csv
import io
import json
import math
import statistics
import sys
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .mixing import Grid, IndexSettings, cell_counts, lacey, mixing_time
from .postprocess import saved_states
from .presets import ParameterError, check_range
from .recorder import atomic_write_bytes, atomic_write_json, read_rows

COLUMNS = ["case", "cohesion", "baffle_ratio", "seed", "cell_size", "threshold", "t_mix_lacey", "t_half_lacey", "cap",
           "recorded_t_mix_lacey", "commit"]


def lacey_series(states: Sequence[Path], radius: float, cell_sizes: Sequence[float],
                 settings: IndexSettings) -> tuple[np.ndarray, dict[float, np.ndarray]]:
    """Times of the states and the Lacey index at each cell size (one pass over the states)."""
    grids = {c: Grid.covering(0.0, 0.0, radius, c) for c in cell_sizes}
    t, m = [], {c: [] for c in cell_sizes}
    for f in states:
        d = np.load(f)
        t.append(float(d["time"]))
        for c, g in grids.items():
            m[c].append(lacey(cell_counts(g, d["x"], d["z"], d["color"]), settings.n_min, settings.weighting))
    return np.array(t), {c: np.array(v) for c, v in m.items()}


def held_mixing_time(t: np.ndarray, m: np.ndarray, threshold: float, hold: float, cap: float, resolution: float) -> float | None:
    """mixing_time, counted only if the index held above the threshold for ``hold`` before the run
    ended (records are ``resolution`` apart) or the run reached the cap (the study's rule there)."""
    tm = mixing_time(t, m, threshold)
    if tm is None or t[-1] >= cap - 0.5 * resolution or t[-1] - tm >= hold - 0.5 * resolution:
        return tm
    return None


def run_rows(case: dict, run_dir: Path, cell_sizes: Sequence[float], thresholds: Sequence[float], hold: float,
             cap: float, resolution: float) -> tuple[list[dict], float | None]:
    """One row per (cell size, threshold) of one run, and the largest difference of the recomputed
    index at the run's own cell size from its recorded one (None: its cell size not among those)."""
    params, states = saved_states(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    settings = IndexSettings(**params["index_settings"])
    if settings.volume_weighted:
        raise ParameterError(f"{run_dir}: volume_weighted indices need particle volumes, which the states do not hold")
    t, by_cell = lacey_series(states, params["preset"]["drum_radius"], cell_sizes, settings)
    own = next((c for c in cell_sizes if math.isclose(c, settings.cell_size)), None)
    recorded = np.array([float(r["lacey"]) for r in read_rows(run_dir / "timeseries.csv")])
    diff = None if own is None else float(np.nanmax(np.abs(by_cell[own] - recorded))) if len(recorded) else None
    out = []
    for c in cell_sizes:
        m = by_cell[c]
        for thr in thresholds:
            out.append(dict(case=case["description"], cohesion=case["cohesion"], baffle_ratio=case["baffle_ratio"],
                            seed=case["seed"], cell_size=c, threshold=thr,
                            t_mix_lacey=held_mixing_time(t, m, thr, hold, cap, resolution),
                            t_half_lacey=mixing_time(t, m, 0.5), cap=float(t[-1]),
                            recorded_t_mix_lacey=summary["t_mix_lacey"], commit=summary.get("commit")))
    return out, diff


def _same(a: float | None, b: float | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and abs(a - b) <= 1e-6)  # summary.json: 9 digits


def markdown(rows: list[dict], cohesions: list[float], ratios: list[float], own: tuple[float, float],
             resolution: float, lacey_diff: float) -> str:
    """Per setting: runs, those not mixed by their end, t_R against the own setting's, every verdict."""
    from . import claims
    settings = sorted({(r["cell_size"], r["threshold"]) for r in rows})
    own_t = {r["case"]: r["t_mix_lacey"] for r in rows if (r["cell_size"], r["threshold"]) == own}
    lines: list[str] = []
    for s in settings:
        rs = [r for r in rows if (r["cell_size"], r["threshold"]) == s]
        est = claims.case_estimates(rs, cap=max(r["cap"] for r in rs), resolution=resolution)
        verdicts = claims.verdicts(est, cohesions, ratios)
        if not lines:
            lines += ["| cell [mm] | threshold | runs | not mixed by their end | t_R / own setting's, runs mixed at both "
                      "(median, range) | " + " | ".join(f"{v['claim']}, {claims.QUANTITIES[v['quantity']]}" for v in verdicts)
                      + " |", "|---" * (5 + len(verdicts)) + "|"]
        rel = [r["t_mix_lacey"] / own_t[r["case"]] for r in rs if r["t_mix_lacey"] is not None and own_t.get(r["case"])]
        spread = f"{statistics.median(rel):.2f} ({min(rel):.2f}–{max(rel):.2f})" if rel else "–"
        cells = []
        for v in verdicts:
            decides = next((c for c in v["comparisons"] if c.get("decides")), None)
            z = f" (Z = {decides['z']:+.2f})" if decides and decides.get("z") is not None else ""
            lean = " \\*" if decides and "unmixed runs at the cap" in decides["why"] else ""
            cells.append(f"{v['verdict']}{z}{lean}")
        mark = " (the runs' own)" if s == own else ""
        lines.append(f"| {1000 * s[0]:g}{mark} | {s[1]:g} | {len(rs)} | {sum(r['t_mix_lacey'] is None for r in rs)} | {spread} | "
                     + " | ".join(cells) + " |")
    same = [r for r in rows if (r["cell_size"], r["threshold"]) == own]
    agree = sum(_same(r["t_mix_lacey"], r["recorded_t_mix_lacey"]) for r in same)
    lines += ["", "\\* C1's combined test counts runs not mixed by their end at that end, a lower bound of their time "
              "(drummix.claims: an unmixed low cohesion leans it towards \"rises\", an unmixed high one towards \"falls\").",
              "", f"Check of the recomputation, at the runs' own setting: t_R as recorded in {agree} of {len(same)} runs; "
              f"the Lacey index differs from the recorded one by at most {lacey_diff:.1e} (timeseries.csv holds 9 digits)."]
    return "\n".join(lines) + "\n"


def sensitivity(sweep, root: Path, results: Path, cell_sizes: Sequence[float], thresholds: Sequence[float],
                progress: Callable[[str], None] = print) -> list[dict]:
    """Recompute every finished run of the folder that kept its states; write the three files.
    ``sweep``: the campaign.Sweep the folder was run with."""
    from .campaign import finished_case, record_resolution
    from .recorder import provenance
    cells, thrs = sorted(set(map(float, cell_sizes))), sorted(set(map(float, thresholds)))
    for c in cells:
        check_range("--cell-size", c, 0 < c < 0.5, "0 < cell size < 0.5 m")
    for x in thrs:
        check_range("--threshold", x, 0 < x < 1, "0 < threshold < 1")
    tree = provenance(sys.argv)
    done = [(c, d) for c in sweep.cases() if (d := finished_case(sweep, root, c, None)) is not None]
    runs = [(c, d) for c, d in done if any((d / "states").glob("state_*.npz"))]
    if not runs:
        raise ParameterError(f"--dir {root}: no finished run with saved states")
    own_cell = float(json.loads((runs[0][1] / "params.json").read_text())["index_settings"]["cell_size"])
    own = (next((c for c in cells if math.isclose(c, own_cell)), None), next((x for x in thrs if math.isclose(x, sweep.threshold)), None))
    if None in own:
        raise ParameterError(f"--cell-size {cells} --threshold {thrs}: include the runs' own setting ({own_cell:g} m, "
                             f"{sweep.threshold:g}), the one the others are compared with")
    resolution = record_resolution(sweep)
    rows: list[dict] = []
    diffs = []
    for i, (c, d) in enumerate(runs, 1):
        got, diff = run_rows(c, d, cells, thrs, sweep.stop_when_mixed, sweep.max_time, resolution)
        rows += got
        diffs.append(diff)
        progress(f"[{i}/{len(runs)}] {c['description']}")
    buf = io.StringIO()
    w = csv.DictWriter(buf, COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r[k] is None else r[k] for k in COLUMNS})
    results.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(results / "sensitivity.csv", buf.getvalue().encode())
    prov = dict(tree, campaign=str(root), sweep=sweep.__dict__, runs=len(runs), cell_sizes=cells, thresholds=thrs, own=own,
                commits=sorted({r["commit"] for r in rows if r["commit"]}))
    atomic_write_json(results / "sensitivity.provenance.json", prov)
    skipped = len(done) - len(runs)
    head = (f"# Mixing-index settings: {len(runs)} runs recomputed from their saved states\n\nCommand: `{prov['command']}` at "
            f"{prov['commit'][:7]}{' (dirty)' if prov['dirty'] else ''}; runs made at "
            f"{', '.join(c[:7] for c in prov['commits'])}" + (f"; {skipped} finished runs without states left out" if skipped else "")
            + ". Lacey index on square cells, cells with at least n_min particles as the runs'; t_R: first record from "
            "which Lacey stays at or above the threshold, counted if it held "
            f"{sweep.stop_when_mixed:g} s before the run ended (each run stopped {sweep.stop_when_mixed:g} s after mixing at its "
            "own setting) or the run reached the cap; otherwise not mixed by its end, and censored there. Verdicts as "
            "`study/claims.md` (drummix.claims).\n\n")
    worst = max((x for x in diffs if x is not None), default=float("nan"))
    atomic_write_bytes(results / "sensitivity.md",
                       (head + markdown(rows, list(sweep.cohesion), list(sweep.baffle_ratio), own, resolution, worst)).encode())
    return rows
