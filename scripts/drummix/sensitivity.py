"""How a campaign's mixing times and verdicts depend on the mixing index's own settings.

    bin/drummix campaign sensitivity campaigns/study.toml --dir ~/study \\
        --cell-size 0.014 --cell-size 0.021 --cell-size 0.028 --threshold 0.8 --threshold 0.9 \\
        --results results/study/sensitivity

For every finished run of the campaign folder that kept its particle states (`states/*.npz`, one
per record; heavy files, never committed) the Lacey index is recomputed at each cell size, and
t_R, t(M = 0.5) and M at 5 and 10 s are read off at each threshold, as the run's own recorder
does (drummix.mixing). A run ends 2 s after its index held above the sweep's threshold at the
sweep's cell size; under another setting it may not have mixed by then: it is censored at its
own end (`cap`), as the cap censors in the study. Each setting's runs then go through the same
estimates and verdicts as the study (drummix.claims). The run's own setting recomputed is a
check of the recomputation: its times must equal the committed ones.

Writes sensitivity.csv (one row per run and setting), sensitivity.md (per setting: runs,
censored, C1's combined score and every verdict, t_R relative to the run's own setting) and
sensitivity.provenance.json.
"""
from __future__ import annotations

import csv
import io
import json
import statistics
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from .mixing import Grid, IndexSettings, cell_counts, lacey, mixing_time
from .presets import ParameterError, check_range
from .recorder import atomic_write_bytes, atomic_write_json

COLUMNS = ["case", "cohesion", "baffle_ratio", "seed", "cell_size", "threshold", "t_mix_lacey", "t_half_lacey",
           "lacey_at_5s", "lacey_at_10s", "cap", "own_t_mix_lacey"]


def lacey_series(run_dir: Path, cell_sizes: Sequence[float], n_min: int = 10,
                 weighting: str = "count") -> tuple[np.ndarray, dict[float, np.ndarray]]:
    """Times of the saved states and the Lacey index at each cell size (one pass over the states)."""
    params = json.loads((run_dir / "params.json").read_text())
    radius = params["preset"]["drum_radius"]
    states = sorted((run_dir / "states").glob("state_*.npz"))
    if not states:
        raise ParameterError(f"{run_dir}/states: no saved states (was the run made with --no-states?)")
    grids = {c: Grid.covering(0.0, 0.0, radius, c) for c in cell_sizes}
    t, m = [], {c: [] for c in cell_sizes}
    for f in states:
        d = np.load(f)
        t.append(float(d["time"]))
        for c, g in grids.items():
            m[c].append(lacey(cell_counts(g, d["x"], d["z"], d["color"], 2), n_min, weighting))
    return np.array(t), {c: np.array(v) for c, v in m.items()}


def run_rows(case: dict, run_dir: Path, cell_sizes: Sequence[float], thresholds: Sequence[float],
             fixed_times: Sequence[float] = (5.0, 10.0)) -> list[dict]:
    """One row per (cell size, threshold) of one run: the times and indices as the study reads them."""
    summary = json.loads((run_dir / "summary.json").read_text())
    settings = IndexSettings(**summary.get("index_settings", json.loads((run_dir / "params.json").read_text())["index_settings"]))
    t, by_cell = lacey_series(run_dir, cell_sizes, settings.n_min, settings.weighting)
    out = []
    for c in cell_sizes:
        m = by_cell[c]
        for thr in thresholds:
            at = {f"lacey_at_{x:g}s": (float(np.interp(x, t, m)) if t[-1] >= x - 1e-9 else None) for x in fixed_times}
            out.append(dict(case=case["description"], cohesion=case["cohesion"], baffle_ratio=case["baffle_ratio"],
                            seed=case["seed"], cell_size=c, threshold=thr, t_mix_lacey=mixing_time(t, m, thr),
                            t_half_lacey=mixing_time(t, m, 0.5), **at, cap=float(t[-1]),
                            own_t_mix_lacey=summary["t_mix_lacey"]))
    return out


def markdown(rows: list[dict], cohesions: list[float], ratios: list[float], own: tuple[float, float],
             resolution: float) -> str:
    """Per setting: runs, censored, every verdict, and t_R against the runs' own setting."""
    from . import claims
    from .claims import QUANTITIES
    settings = sorted({(r["cell_size"], r["threshold"]) for r in rows})
    own_t = {(r["case"]): r["t_mix_lacey"] for r in rows if (r["cell_size"], r["threshold"]) == own}
    names = None
    lines = []
    for s in settings:
        rs = [r for r in rows if (r["cell_size"], r["threshold"]) == s]
        est = claims.case_estimates(rs, cap=max(r["cap"] for r in rs), resolution=resolution)
        v = claims.verdicts(est, cohesions, ratios)
        if names is None:
            names = [(x["claim"], x["quantity"]) for x in v]
            lines += ["| cell [mm] | threshold | runs | not mixed by their end | t_R / own setting's (median, range) | "
                      + " | ".join(f"{c}, {QUANTITIES[q]}" for c, q in names) + " |",
                      "|---" * (5 + len(names)) + "|"]
        rel = [r["t_mix_lacey"] / own_t[r["case"]] for r in rs if r["t_mix_lacey"] is not None and own_t.get(r["case"])]
        spread = f"{statistics.median(rel):.2f} ({min(rel):.2f}–{max(rel):.2f})" if rel else "–"
        cells = []
        for x in v:
            z = next((c.get("z") for c in x["comparisons"] if c.get("decides")), None)
            cells.append(f"{x['verdict']}" + (f" (Z = {z:+.2f})" if z is not None else ""))
        mark = " (the runs' own)" if s == own else ""
        lines.append(f"| {1000 * s[0]:g}{mark} | {s[1]:g} | {len(rs)} | {sum(r['t_mix_lacey'] is None for r in rs)} | {spread} | "
                     + " | ".join(cells) + " |")
    same = [r for r in rows if (r["cell_size"], r["threshold"]) == own]
    equal = sum(r["own_t_mix_lacey"] is not None and r["t_mix_lacey"] is not None
                and abs(r["t_mix_lacey"] - r["own_t_mix_lacey"]) <= 1e-6 for r in same)  # summary.json: 9 digits
    mixed = sum(r["own_t_mix_lacey"] is not None for r in same)
    lines += ["", f"Check: at the runs' own setting the recomputed t_R equals the recorded one (to its 9 digits) in {equal} "
              f"of {mixed} mixed runs."]
    return "\n".join(lines) + "\n"


def sensitivity(sweep, root: Path, results: Path, cell_sizes: Sequence[float], thresholds: Sequence[float],
                progress=print) -> list[dict]:
    """Recompute every finished run of the folder that kept its states; write the three files."""
    from .campaign import case_status, expected_parameters
    from .main import option_actions
    from .recorder import provenance
    for c in cell_sizes:
        check_range("--cell-size", c, 0 < c < 0.5, "0 < cell size < 0.5 m")
    for x in thresholds:
        check_range("--threshold", x, 0 < x < 1, "0 < threshold < 1")
    tree = provenance(sys.argv)
    rows, runs = [], 0
    cases = sweep.cases()
    for i, c in enumerate(cases, 1):
        d = root / "cases" / c["description"]
        if case_status(d, expected_parameters(sweep, c)) != "done" or not any((d / "states").glob("state_*.npz")):
            continue
        rows += run_rows(c, d, cell_sizes, thresholds)
        runs += 1
        progress(f"[{i}/{len(cases)}] {c['description']}")
    if not rows:
        raise ParameterError(f"--dir {root}: no finished run with saved states")
    own_cell = float(json.loads((root / "cases" / rows[0]["case"] / "params.json").read_text())["index_settings"]["cell_size"])
    own = (own_cell, float(sweep.threshold))
    if own[0] not in cell_sizes or own[1] not in thresholds:
        raise ParameterError(f"--cell-size {list(cell_sizes)} --threshold {list(thresholds)}: include the runs' own "
                             f"setting ({own_cell:g} m, {sweep.threshold:g}), the one the others are compared with")
    resolution = float(sweep.options.get("record_interval", option_actions()["record_interval"].default))
    buf = io.StringIO()
    w = csv.DictWriter(buf, COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r[k] is None else r[k] for k in COLUMNS})
    results.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(results / "sensitivity.csv", buf.getvalue().encode())
    prov = dict(tree, campaign=str(root), runs=runs, cell_sizes=list(cell_sizes), thresholds=list(thresholds), own=own)
    atomic_write_json(results / "sensitivity.provenance.json", prov)
    head = (f"# Mixing-index settings: {runs} runs recomputed from their saved states\n\nCommand: `{prov['command']}` at "
            f"{prov['commit'][:7]}{' (dirty)' if prov['dirty'] else ''}. Lacey index on square cells, cells with "
            f"≥ n_min particles as the runs'; t_R: first record from which Lacey stays ≥ the threshold; a run is not mixed "
            "if it ended (2 s after mixing at its own setting, or at the cap) before that; verdicts as `study/claims.md` "
            "(drummix.claims), each run censored at its own end.\n\n")
    atomic_write_bytes(results / "sensitivity.md",
                       (head + markdown(rows, list(sweep.cohesion), list(sweep.baffle_ratio), own, resolution)).encode())
    return rows
