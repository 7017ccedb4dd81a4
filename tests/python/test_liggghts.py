"""drummix.liggghts: the LIGGGHTS deck of the paper drum, written and run (a short run of a small
bed in the real drum mesh), and its refusals."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drummix import liggghts as L
from drummix.presets import paper_preset

REPO = Path(__file__).resolve().parents[2]
MESH = REPO / "meshes" / "periodic" / "drum_R200_L60_nb4_lb0.500.stl"


def small_bed(n_side: int = 6):
    """n_side^2 x 2 spheres of the paper's size in a block at the bottom of the drum."""
    d = 0.007
    xs = (np.arange(n_side) - (n_side - 1) / 2) * 1.05 * d
    x, y, z = np.meshgrid(xs, [0.015, 0.045], -0.2 + 0.02 + np.arange(n_side) * 1.05 * d, indexing="ij")
    return dict(x=x.ravel(), y=y.ravel(), z=z.ravel())


DT = 1e-4  # [s], the short runs' time step


def run_in_drum(tmp_path: Path, p, steps: int, every: int) -> "L.Timing":
    """The deck for the bed written to tmp_path/bed.data, in the paper drum's mesh, run for
    `steps` steps of DT with a dump every `every` steps into tmp_path/dumps."""
    L.write_ascii_stl(MESH, tmp_path / "drum.stl")
    (tmp_path / "dumps").mkdir()
    deck = L.Deck(duration=steps * DT, dt=DT, skin=0.00175, record_interval=every * DT)
    (tmp_path / "drum.in").write_text(L.input_deck(p, deck, tmp_path / "bed.data", tmp_path / "drum.stl", tmp_path / "dumps"))
    return L.run(tmp_path / "drum.in", 1, log=tmp_path / "log.lammps", timeout=300)


def test_deck_matches_the_preset(tmp_path):
    p = paper_preset(4500.0, rolling_model="relative")
    n = L.write_data(tmp_path / "bed.data", small_bed(), p, margin=0.05)
    data = (tmp_path / "bed.data").read_text().splitlines()
    assert f"{n} atoms" in data and "0 0.059999999999999998 ylo yhi" in data
    first = data[data.index("Atoms") + 2].split()
    assert first[1] == "1" and float(first[2]) == p.particle_diameter and float(first[3]) == p.particle.density
    deck = L.Deck(duration=1.0, dt=1e-4, skin=0.00175)
    text = L.input_deck(p, deck, tmp_path / "bed.data", tmp_path / "drum.stl", None)
    assert "pair_style gran model hertz tangential history cohesion sjkr2 rolling_friction cdt" in text
    assert f"youngsModulus peratomtype {p.particle.young:.17g}" in text  # E = 2 G (1 + nu) = 2.5e5 Pa
    assert "cohesionEnergyDensity peratomtypepair 2 4500 4500 4500 4500" in text
    assert "period 6" in text and "axis 0. 1. 0." in text  # 10 rpm about +y, as DrumRotationEngine
    assert "run 10000" in text and "neighbor 0.00175 bin" in text and "dump" not in text
    for bad, msg in ((dict(duration=math.inf), "duration"), (dict(dt=0.0), "dt"), (dict(skin=0.0), "skin")):
        kw = dict(duration=1.0, dt=1e-4, skin=0.00175) | bad
        with pytest.raises(ValueError, match=msg):
            L.check_same_scene(p, L.Deck(**kw))
    with pytest.raises(ValueError, match="periodic=False"):
        L.check_same_scene(p.with_overrides(periodic=False), deck)
    with pytest.raises(ValueError, match="rolling_friction cdt with rolling_model='standard'"):
        L.check_same_scene(p.with_overrides(rolling_model="standard"), deck)
    with pytest.raises(ValueError, match="rolling_friction epsd2 with rolling_model='relative'"):
        L.check_same_scene(p, L.Deck(duration=1.0, dt=1e-4, skin=0.00175, rolling="epsd2"))
    with pytest.raises(ValueError, match="ramp_time=1.0"):
        L.check_same_scene(p.with_overrides(ramp_time=1.0), deck)


@pytest.mark.skipif(L.available() is None, reason="liggghts not installed (scripts/test.sh installs Debian's liggghts)")
def test_short_liggghts_run_in_the_drum_mesh(tmp_path):
    """200 steps of a 72-sphere bed falling in the paper drum: LIGGGHTS reads our files, keeps every
    particle in the drum, and its timing and dumps are read back; the bed falls by g t^2 / 2 at first."""
    p = paper_preset(4500.0, rolling_model="relative")
    bed = small_bed()
    n = L.write_data(tmp_path / "bed.data", bed, p, margin=0.05)
    t = run_in_drum(tmp_path, p, 200, 10)
    assert (tmp_path / "drum.stl").read_text().startswith("solid")
    dt = DT
    assert t.steps == 200 and t.atoms == n == 72 and t.loop_seconds > 0 and t.particle_steps_per_second > 0
    # Its breakdown: the sections add up to the loop time (each printed to 6 digits), and the bed,
    # falling 2 mm in the 20 ms (g t^2 / 2), beyond half the 1.75 mm skin, made LIGGGHTS rebuild its lists.
    assert {"Pair", "Neigh", "Comm", "Outpt", "Other"} <= set(t.sections)
    assert sum(t.sections.values()) == pytest.approx(t.loop_seconds, rel=1e-4)
    assert t.neighbour_builds is not None and t.neighbour_builds >= 1
    dumps = L.dump_times(tmp_path / "dumps", dt)
    assert len(dumps) == 21 and dumps[0][0] == 0.0
    first, early = L.read_dump(dumps[0][1]), L.read_dump(dumps[1][1])
    assert np.allclose(first["z"], bed["z"])
    # 10 steps of free fall before any contact (the block starts 13 mm above the wall): LIGGGHTS'
    # velocity Verlet gives exactly g t^2 / 2 (YADE's leapfrog from rest: g dt^2 n(n+1)/2).
    fall = 9.81 * (10 * dt) ** 2 / 2
    assert np.allclose(bed["z"] - early["z"], fall, rtol=1e-6)
    last = L.read_dump(dumps[-1][1])
    assert np.all(np.hypot(last["x"], last["z"]) < 0.2)


def test_timing_reads_the_first_runs_breakdown():
    """Two run commands (a warm-up, then the measured one): the Loop time is the first's, and so
    are its sections and builds, not the second's."""
    def run(loop, pair, builds):
        return (f"Loop time of {loop} on 1 procs for 10 steps with 5 atoms, finish time X\n\n\n"
                f"Pair  time (%) = {pair} (50)\nNeigh time (%) = 0.25 (25)\nComm  time (%) = 0.125 (12.5)\n"
                f"Outpt time (%) = 0 (0)\nModfy time (%) = 0 (0)\nOther time (%) = 0.125 (12.5)\n\nNeighbor list builds = {builds}\n"
                "Dangerous builds = 0\n")
    t = L.timing(run(1.0, 0.5, 3) + run(9.0, 7.0, 8), 0, 2.0)
    assert t.loop_seconds == 1.0 and t.steps == 10 and t.atoms == 5 and t.neighbour_builds == 3
    assert t.sections == {"Pair": 0.5, "Neigh": 0.25, "Comm": 0.125, "Outpt": 0.0, "Modfy": 0.0, "Other": 0.125}
    assert L.timing("Loop time of 1 on 1 procs for 10 steps with 5 atoms\n", 0, 1.0).neighbour_builds is None


def test_failed_run_reports_liggghts_message(tmp_path):
    if L.available() is None:
        pytest.skip("liggghts not installed")
    (tmp_path / "bad.in").write_text("atom_style granular\nnosuchcommand 1\n")
    with pytest.raises(RuntimeError, match="Unknown command"):
        L.run(tmp_path / "bad.in", 1)


@pytest.mark.skipif(L.available() is None, reason="liggghts not installed")
def test_bed_series_from_dumps_uses_drummix_indices(tmp_path):
    """The indices of a LIGGGHTS run, from its dumps, are drummix's: the first dump gives the
    same Lacey index as the bed it started from, computed directly."""
    from drummix.mixing import Grid, IndexSettings, indices
    p = paper_preset(4500.0, rolling_model="relative")
    bed = small_bed()
    colors = (bed["z"] > np.median(bed["z"])).astype(int)
    L.write_data(tmp_path / "bed.data", bed, p, margin=0.05)
    run_in_drum(tmp_path, p, 50, 10)
    dt = DT
    rows = L.bed_series(tmp_path / "dumps", dt, colors, p, cell_size=0.021, n_min=1)
    assert [r["time"] for r in rows] == pytest.approx([0, 0.001, 0.002, 0.003, 0.004, 0.005])
    direct = indices(Grid.covering(0.0, 0.0, 0.2, 0.021), IndexSettings(cell_size=0.021, n_min=1), bed["x"], bed["z"], colors)
    assert rows[0]["lacey"] == pytest.approx(direct["lacey"], abs=1e-12)
    assert all(r["particles"] == 72 for r in rows)


@pytest.mark.skipif(L.available() is None, reason="liggghts not installed")
def test_moving_bed_taken_up_with_its_velocities(tmp_path):
    """A bed written with motion=True starts with its velocities: 5 steps of free fall (no contact
    yet) keep vx and vy and change vz by -g t (velocity Verlet). The spins are written (the
    section's last three columns; the dump holds no spin to check them by). A state without the
    spins is refused, naming them."""
    p = paper_preset(4500.0, rolling_model="relative")
    bed = small_bed()
    n = len(bed["x"])
    rng = np.random.default_rng(1)
    # Relative speeds <= 0.02 m/s close the 0.35 mm gaps by at most 0.01 mm in 5 steps, and the
    # baffle beside the block (0.175 mm away, at 0.19 m/s) comes 0.1 mm closer: no contact yet.
    bed |= dict(vx=rng.uniform(-0.01, 0.01, n), vy=rng.uniform(-0.01, 0.01, n), vz=rng.uniform(0.0, 0.01, n),
                wx=np.zeros(n), wy=np.full(n, 3.0), wz=np.zeros(n), radius=np.full(n, 0.0035))
    L.write_data(tmp_path / "bed.data", bed, p, margin=0.05, motion=True)
    text = (tmp_path / "bed.data").read_text().splitlines()
    assert len(text) - text.index("Velocities") - 2 == n
    assert [float(v) for v in text[text.index("Velocities") + 2].split()[4:]] == [0.0, 3.0, 0.0]
    run_in_drum(tmp_path, p, 5, 5)
    dt = DT
    first, last = (L.read_dump(f) for _, f in L.dump_times(tmp_path / "dumps", dt))
    for d in (first, last):  # no contact, no drag: vx and vy kept to the bit
        assert np.array_equal(d["vx"], bed["vx"]) and np.array_equal(d["vy"], bed["vy"])
    assert np.allclose(last["vz"], bed["vz"] - 9.81 * 5 * dt, rtol=0, atol=1e-15)  # rounding of the 5 additions
    with pytest.raises(ValueError, match="missing wx, wy, wz"):
        L.write_data(tmp_path / "b.data", {k: v for k, v in bed.items() if not k.startswith("w")}, p, 0.05, motion=True)
