"""Summaries and figures of a drum run, and their recomputation from saved particle states.

    PYTHONPATH=scripts python3 -m drummix.postprocess OUT [--cell-size M] [--n-min N]
        [--weighting count|equal] [--threshold X] [--into DIR]

recomputes every index of OUT/timeseries.csv from OUT/states/*.npz with (possibly other)
settings, and writes timeseries.csv, summary.json and the figures into DIR (default
OUT/post-<cell>mm-n<N>-<weighting>). Plain Debian python3 with numpy, scipy and matplotlib.
"""
from __future__ import annotations

import math

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from .mixing import Grid, IndexSettings, active_mask, bed_metrics, fit_exponential, mixing_time
from .presets import ParameterError
from .recorder import CsvSeries, atomic_write_json, provenance, read_rows


FLOW_COLUMNS = ("angle_of_repose", "active_thickness", "active_speed")


def flow_means(rows: Sequence[dict], t_from: float, t_to: float = math.inf) -> dict[str, float | None]:
    """The flow diagnostics (FLOW_COLUMNS) averaged over the records with t_from <= time <= t_to
    (NaN records left out; None where none is finite)."""
    t = np.array([float(r["time"]) for r in rows])
    kept = (t >= t_from) & (t <= t_to)
    out: dict[str, float | None] = {}
    for col in FLOW_COLUMNS:
        vals = np.array([float(r[col]) for r in rows])[kept]
        out[col] = float(np.nanmean(vals)) if np.isfinite(vals).any() else None
    return out


def summarise(rows: Sequence[dict], threshold: float, rev_per_s: float, late_window: float = 2.0) -> dict:
    """t_R by both indices (first time at or above ``threshold`` for good; None if never),
    exponential fits, final values and the flow diagnostics averaged over the last window."""
    t = np.array([float(r["time"]) for r in rows])
    out: dict = dict(threshold=threshold)
    for name in ("lacey", "entropy"):
        v = np.array([float(r[name]) for r in rows])
        tm = mixing_time(t, v, threshold)
        fit = fit_exponential(t, v)
        out[f"t_mix_{name}"] = tm
        out[f"t_mix_{name}_revolutions"] = None if tm is None else tm * rev_per_s
        out[f"fit_{name}"] = None if fit is None else dict(tau=fit.tau, m_inf=fit.m_inf, m0=fit.m0, r2=fit.r2)
        out[f"final_{name}"] = float(v[-1])
    for col, mean in flow_means(rows, t[-1] - late_window).items():
        out[f"{col}_mean_last_{late_window:g}s"] = mean
    return out


def write_figures(out: Path, rows: Sequence[dict], summary: dict, threshold: float, rev_per_s: float,
                  state: dict, radius: float, diameter: float) -> None:
    """mixing_curve.png (Lacey), entropy_curve.png and velocity_field.png of the last state."""
    from . import plots
    t = np.array([float(r["time"]) for r in rows])
    for name, label, fname in (("lacey", "Lacey index M [-]", "mixing_curve.png"),
                               ("entropy", "entropy index $M_S$ [-]", "entropy_curve.png")):
        v = np.array([float(r[name]) for r in rows])
        plots.index_curve(out / fname, t, {name: v}, threshold, {name: summary[f"t_mix_{name}"]}, rev_per_s, ylabel=label)
    s = state
    plots.velocity_field(out / "velocity_field.png", s["x"], s["z"], s["vx"], s["vz"], radius, 3 * diameter,
                         active=active_mask(s["x"], s["z"], s["vx"], s["vz"], 0.0, radius, diameter),
                         title=f"t = {t[-1]:.1f} s: transverse velocity, active layer outlined")


def saved_states(run_dir: Path) -> tuple[dict, list[Path]]:
    """A run's params.json and its saved states, one per record of its timeseries.csv (state_<record>.npz):
    states beyond its last record are left over from an earlier, longer attempt, not the run's."""
    params = json.loads((run_dir / "params.json").read_text())
    states = sorted((run_dir / "states").glob("state_*.npz"))
    if not states:
        raise ParameterError(f"{run_dir}/states: no saved states (was the run made with --no-states?)")
    if (run_dir / "timeseries.csv").exists():
        wanted = [run_dir / "states" / f"state_{int(r['record']):05d}.npz" for r in read_rows(run_dir / "timeseries.csv")]
        missing = [f.name for f in wanted if not f.exists()]
        if missing:
            raise ParameterError(f"{run_dir}/states: {len(missing)} of the time series' records have no state ({missing[0]}, ...)")
        states = wanted
    return params, states


def recompute(run_dir: Path, settings: IndexSettings, threshold: float, into: Path, figures: bool = True) -> dict:
    """Indices and diagnostics of every saved state of ``run_dir`` with ``settings``."""
    params, states = saved_states(run_dir)
    pre = params["preset"]
    radius, diameter = pre["drum_radius"], pre["particle_diameter"]
    settings.validate()
    grid = Grid.covering(0.0, 0.0, radius, settings.cell_size)
    into.mkdir(parents=True, exist_ok=True)
    csv_path = into / "timeseries.csv"
    if csv_path.exists():
        csv_path.unlink()
    cols = ["time", "lacey", "entropy", "cells_used", "mean_per_cell", "angle_of_repose", "active_thickness", "active_speed"]
    series = CsvSeries(csv_path, cols)
    last = None
    for f in states:
        d = np.load(f)
        last = {k: d[k].astype(float) if k != "color" else d[k] for k in ("x", "z", "vx", "vz", "color")}
        series.append(dict(time=float(d["time"]), **bed_metrics(last["x"], last["z"], last["vx"], last["vz"], last["color"],
                                                                grid, settings, radius, diameter)))
    rows = read_rows(csv_path)
    rev_per_s = pre["rpm"] / 60.0
    summary = dict(provenance(sys.argv), source=str(run_dir), index_settings=settings.as_dict(),
                   **summarise(rows, threshold, rev_per_s))
    if figures:
        write_figures(into, rows, summary, threshold, rev_per_s, last, radius, diameter)
    atomic_write_json(into / "summary.json", summary)
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="drummix postprocess", description="Recompute a run's indices from its saved states.")
    ap.add_argument("run", type=Path, help="output folder of a drum run (holds params.json and states/)")
    ap.add_argument("--cell-size", type=float, default=None, help="grid cell size [m] (default: the run's)")
    ap.add_argument("--n-min", type=int, default=None, help="minimum particles per cell [-] (default: the run's)")
    ap.add_argument("--weighting", choices=["count", "equal"], default=None, help="Lacey variance weights (default: the run's)")
    ap.add_argument("--threshold", type=float, default=0.9, help="mixing threshold for t_R [-]")
    ap.add_argument("--into", type=Path, default=None, help="output folder")
    a = ap.parse_args(argv)
    try:
        base = json.loads((a.run / "params.json").read_text())["index_settings"]
    except (OSError, KeyError, json.JSONDecodeError) as exc:
        ap.exit(2, f"error: {a.run}/params.json: {exc}\n")
    s = IndexSettings(cell_size=a.cell_size or base["cell_size"], n_min=a.n_min or base["n_min"],
                      weighting=a.weighting or base["weighting"])
    into = a.into or a.run / f"post-{s.cell_size * 1e3:g}mm-n{s.n_min}-{s.weighting}"
    try:
        r = recompute(a.run, s, a.threshold, into)
    except ParameterError as exc:
        ap.exit(2, f"error: {exc}\n")
    print(f"{into}: t_R Lacey = {r['t_mix_lacey']}, entropy = {r['t_mix_entropy']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
