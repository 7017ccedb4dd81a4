"""Mixing times and verdicts recomputed at other index settings from saved states
(drummix.sensitivity), on synthetic beds whose mixing times are known by construction."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from drummix import campaign as cp
from drummix import sensitivity as sv
from drummix.presets import ParameterError

R = 0.2
CELL_FINE, CELL_OWN = 0.014, 0.028  # the fine grid's stripes are 14 mm wide (see bed())


def bed(kind: str, rng: np.random.Generator, n: int = 4000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Particles uniform over the lower half of a 0.19 m disk, coloured 'layers' (by height:
    segregated at every cell size), 'stripes' (vertical stripes one fine cell wide, on the fine
    grid's lines: segregated at 14 mm, while every 28 mm cell holds as much of each colour:
    mixed) or 'random' (mixed at every size)."""
    r, a = 0.19 * np.sqrt(rng.random(n)), np.pi * (1 + rng.random(n))
    x, z = r * np.cos(a), r * np.sin(a)
    if kind == "layers":
        c = (z > np.median(z)).astype(int)
    elif kind == "stripes":
        x0 = -0.5 * np.ceil(2 * R / CELL_FINE) * CELL_FINE  # drummix.mixing.Grid.covering's origin
        c = (np.floor((x - x0) / CELL_FINE).astype(int) % 2)
    else:
        c = rng.integers(0, 2, n)
    return x, z, c


def fake_run(d: Path, sweep: cp.Sweep, case: dict, t_change: float, after: str, end: float, seed: int,
             stale: int = 0) -> None:
    """A finished run: layered until t_change, then `after`, a state every 0.1 s record to `end`,
    its time series with the index at its own cell size (28 mm); `stale` more states past its last
    record (left by an earlier, longer attempt), fully mixed."""
    from drummix.mixing import Grid, cell_counts, lacey
    rng = np.random.default_rng(seed)
    (d / "states").mkdir(parents=True)
    times = np.arange(0.0, end + 1e-9, 0.1)
    lines = ["record,time,lacey"]
    for i, t in enumerate(np.concatenate([times, end + 0.1 * np.arange(1, stale + 1)])):
        x, z, c = bed("layers" if t < t_change - 1e-9 else after if i < len(times) else "random", rng)
        np.savez(d / "states" / f"state_{i:05d}.npz", time=t, x=x, z=z, vx=0 * x, vz=0 * x, color=c)
        if i < len(times):
            lines.append(f"{i},{t:.9g},{lacey(cell_counts(Grid.covering(0, 0, R, CELL_OWN), x, z, c)):.9g}")
    (d / "timeseries.csv").write_text("\n".join(lines) + "\n")
    settings = dict(cell_size=CELL_OWN, n_min=10, weighting="count", volume_weighted=False)
    (d / "params.json").write_text(json.dumps(dict(parameters=cp.expected_parameters(sweep, case),
                                                   preset=dict(drum_radius=R), index_settings=settings)))
    (d / "summary.json").write_text(json.dumps(dict(t_mix_lacey=round(t_change, 9), commit="abc1234def")))


def test_times_follow_the_cell_size_and_unmixed_runs_are_censored_at_their_end(tmp_path):
    """k = 1500 turns random at 5.0 / 5.2 s, k = 4500 striped at 10.0 / 10.4 s, runs to 13 s. At
    28 mm (the runs' own) both are mixed from then on: t_R = the change, t_R rises with cohesion
    at both seeds (C1 by its combined test; Welch by hand: 5.1 +- 0.14 against 10.2 +- 0.28 s,
    t = 23, one-sided p < 1e-4); at 14 mm the stripes are segregated, so k = 4500 never mixes:
    censored at each run's end (13 s), which C1's verdict there is marked for. The states left
    past the last record (fully mixed) are not read. A check that cannot pass by accident: the
    stripes' Lacey index differs by more than 0.9 between the sizes. Settings asked twice count once."""
    sweep = cp.Sweep(cohesion=(1500.0, 4500.0), baffle_ratio=(0.0,), repeats=2, threshold=0.9)
    root = tmp_path / "camp"
    for c in sweep.cases():
        hi = c["cohesion"] == 4500.0
        t = (10.0 if hi else 5.0) * (1.04 if c["seed"] == 2 else 1.0)
        fake_run(root / "cases" / c["description"], sweep, c, t, "stripes" if hi else "random", 13.0, c["seed"], stale=25)
    rows = sv.sensitivity(sweep, root, tmp_path / "out", [CELL_FINE, CELL_OWN, CELL_FINE], [0.8, 0.9, 0.9],
                          progress=lambda _: None)
    got = {(r["case"], r["cell_size"], r["threshold"]): r for r in rows}
    for c in sweep.cases():
        t = (10.0 if c["cohesion"] == 4500.0 else 5.0) * (1.04 if c["seed"] == 2 else 1.0)
        for thr in (0.8, 0.9):
            assert got[(c["description"], CELL_OWN, thr)]["t_mix_lacey"] == pytest.approx(t, abs=1e-9)
            fine = got[(c["description"], CELL_FINE, thr)]
            if c["cohesion"] == 4500.0:
                assert fine["t_mix_lacey"] is None and fine["cap"] == pytest.approx(13.0)
            else:
                assert fine["t_mix_lacey"] == pytest.approx(t, abs=1e-9)
    md = (tmp_path / "out" / "sensitivity.md").read_text()
    assert "t_R as recorded in 4 of 4 runs; the Lacey index differs from the recorded one by at most" in md
    own_line = next(line for line in md.splitlines() if line.startswith("| 28 (the runs' own) | 0.9 |"))
    assert "| 4 | 0 | 1.00 (1.00–1.00) | supported (Z = +" in own_line
    fine_line = next(line for line in md.splitlines() if line.startswith("| 14 | 0.9 |"))
    assert "| 4 | 2 |" in fine_line and "(Z = +" in fine_line and "\\*" in fine_line  # two runs not mixed by their end
    # the stripes really separate the sizes (the test above could not pass with one grid)
    from drummix.mixing import Grid, cell_counts, lacey
    x, z, c = bed("stripes", np.random.default_rng(0))
    m = {s: lacey(cell_counts(Grid.covering(0, 0, R, s), x, z, c, 2)) for s in (CELL_FINE, CELL_OWN)}
    assert m[CELL_OWN] - m[CELL_FINE] > 0.9
    assert (tmp_path / "out" / "sensitivity.csv").read_text().count("\n") == 1 + 4 * 4


def test_the_runs_own_setting_must_be_among_those_asked_and_ranges_are_named(tmp_path):
    sweep = cp.Sweep(cohesion=(1500.0,), baffle_ratio=(0.0,), repeats=1)
    c = sweep.cases()[0]
    fake_run(tmp_path / "cases" / c["description"], sweep, c, 1.0, "random", 3.0, 1)
    with pytest.raises(ParameterError, match="include the runs' own setting"):
        sv.sensitivity(sweep, tmp_path, tmp_path / "out", [CELL_FINE], [0.9], progress=lambda _: None)
    with pytest.raises(ParameterError, match=r"--threshold.*1\.5"):
        sv.sensitivity(sweep, tmp_path, tmp_path / "out", [CELL_OWN], [1.5], progress=lambda _: None)
    with pytest.raises(ParameterError, match="no finished run with saved states"):
        sv.sensitivity(sweep, tmp_path / "none", tmp_path / "out", [CELL_OWN], [0.9], progress=lambda _: None)


def test_the_command_line(tmp_path, capsys):
    """`campaign sensitivity SWEEP --dir ... --cell-size ... --threshold ... --results ...`."""
    sweep_file = tmp_path / "one.toml"
    sweep_file.write_text("cohesion = [1500]\nbaffle_ratio = [0.0]\nrepeats = 1\n")
    sweep = cp.load_sweep(sweep_file)
    c = sweep.cases()[0]
    fake_run(tmp_path / "camp" / "cases" / c["description"], sweep, c, 1.0, "random", 3.0, 1)
    assert cp.main(["sensitivity", str(sweep_file), "--dir", str(tmp_path / "camp"), "--cell-size", str(CELL_OWN),
                    "--cell-size", str(CELL_FINE), "--threshold", "0.9", "--results", str(tmp_path / "out")]) == 0
    assert "sensitivity.md: 2 rows" in capsys.readouterr().out
    assert "t_R as recorded in 1 of 1 runs" in (tmp_path / "out" / "sensitivity.md").read_text()
    with pytest.raises(SystemExit):
        cp.main(["sensitivity", str(sweep_file), "--dir", str(tmp_path / "camp"), "--cell-size", "0.9",
                 "--threshold", "0.9", "--results", str(tmp_path / "out")])
    assert "--cell-size" in capsys.readouterr().err


def test_a_crossing_counts_only_if_it_held_as_the_runs_stop_rule_asks():
    """Layered to 12.6 s, mixed from then to the end at 13 s: held 0.4 s, less than the 2 s the
    runs' stop rule asks, so not mixed by its end; unless it reached the cap (the study counts a
    run that crossed before the cap), or the hold asked is shorter."""
    t = np.round(np.arange(0.0, 13.0 + 1e-9, 0.1), 10)
    m = np.where(t >= 12.6 - 1e-9, 1.0, 0.1)
    assert sv.held_mixing_time(t, m, 0.9, hold=2.0, cap=60.0, resolution=0.1) is None
    assert sv.held_mixing_time(t, m, 0.9, hold=2.0, cap=13.0, resolution=0.1) == pytest.approx(12.6)
    assert sv.held_mixing_time(t, m, 0.9, hold=0.4, cap=60.0, resolution=0.1) == pytest.approx(12.6)


def test_volume_weighted_runs_are_refused(tmp_path):
    sweep = cp.Sweep(cohesion=(1500.0,), baffle_ratio=(0.0,), repeats=1)
    c = sweep.cases()[0]
    d = tmp_path / "cases" / c["description"]
    fake_run(d, sweep, c, 1.0, "random", 3.0, 1)
    params = json.loads((d / "params.json").read_text())
    params["index_settings"]["volume_weighted"] = True
    (d / "params.json").write_text(json.dumps(params))
    with pytest.raises(ParameterError, match="volume_weighted"):
        sv.sensitivity(sweep, tmp_path, tmp_path / "out", [CELL_OWN], [0.9], progress=lambda _: None)
