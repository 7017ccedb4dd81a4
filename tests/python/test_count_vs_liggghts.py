"""bench/count_vs_liggghts.py and bench/export_scene.py: a saved drum taken up by LIGGGHTS at the
same instant, and both codes' instructions counted (the count itself is not a test; one tiny
drum runs end to end)."""
from __future__ import annotations

import importlib.util
import json
import shutil

import numpy as np
import pytest

from conftest import REPO
from drummix import liggghts

spec = importlib.util.spec_from_file_location("count_vs_liggghts", REPO / "bench" / "count_vs_liggghts.py")
cv = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cv)

needs_liggghts = pytest.mark.skipif(liggghts.available() is None, reason="liggghts not installed (scripts/test.sh installs it)")


@needs_liggghts
def test_the_exported_instant_is_read_by_liggghts(tiny_drum, tmp_path):
    """The export holds the saved scene's drum, materials and motion, spheres and facets in one
    frame (the drum's axis through x = z = 0: every sphere inside R, the shell's corners on it);
    the deck written from it reads the moving bed (Velocities) and runs its two runs."""
    scene = cv.export(tiny_drum, tmp_path)
    assert scene["spheres"] == 300 and scene["facets"] > 0 and scene["rolling_model"] == "relative"
    assert scene["particle"]["cohesion"] == 4500.0 and scene["rpm"] == 10.0
    assert scene["drum_length"] == pytest.approx(0.035, rel=1e-12)
    assert scene["drum_radius"] == pytest.approx(0.07, rel=1e-3)  # the polygon's vertices lie on R
    assert scene["verlet_dist"] > 0
    bed = np.load(tmp_path / "scene.npz")
    assert len(bed["x"]) == 300 and np.abs(bed["vz"]).max() > 0  # the bed turns with the drum
    # Inside the shell up to an overlap of a tenth of a radius (soft particles press into the wall
    # by a few per cent of theirs); a frame left unshifted would put them half a cell (87.5 mm) off.
    assert np.all(np.hypot(bed["x"], bed["z"]) + 0.9 * bed["radius"] <= scene["drum_radius"])
    stl = (tmp_path / "drum.stl").read_text()
    corners = np.array([[float(v) for v in ln.split()[1:]] for ln in stl.splitlines() if ln.startswith("vertex ")])
    assert len(corners) == 3 * scene["facets"]
    assert np.hypot(corners[:, 0], corners[:, 2]).max() == pytest.approx(scene["drum_radius"], rel=1e-12)
    assert np.mean(np.isclose(np.hypot(corners[:, 0], corners[:, 2]), scene["drum_radius"], rtol=1e-9)) > 0.3  # the shell
    deck, settings = cv.liggghts_deck(scene, tmp_path, steps=20, warmup=5)
    assert settings["skin"] == pytest.approx(2 * scene["verlet_dist"])
    text = deck.read_text()
    assert text.endswith("run 5\nrun 20\n") and "c_nc" in text
    assert "Velocities" in (deck.parent / "bed.data").read_text()
    t = liggghts.run(deck, 1, timeout=300)
    assert t.atoms == 300 and t.steps == 5  # the first run's timing line


@needs_liggghts
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_counts_end_to_end(tiny_drum, tmp_path):
    """Both codes counted over 10 steps of the tiny drum: instructions a step and a particle-step,
    each code's top functions (shares of its total, in decreasing order), the ratio, provenance,
    with the simulated cache and branch misses; and timed natively over 100 steps of the same
    window, alone and at once on one CPU (one round each: both rates and their ratio)."""
    out = tmp_path / "count.json"
    assert cv.main(["--state", str(tiny_drum), "--steps", "10", "--warmup", "2", "--time-steps", "100", "--rounds", "1", "--cache-sim",
                    "--concurrent-seconds", "1",
                    "--cpu", "0", "--out", str(out)]) == 0
    r = json.loads(out.read_text())
    for code in ("ours", "liggghts"):
        c = r[code]
        assert c["steps"] == 10 and c["instructions"] > 0
        assert c["per_particle_step"] == pytest.approx(c["instructions"] / 10 / 300)
        assert c["D1_misses"] > c["L2_misses"] >= 0 and c["mispredicted_branches"] > 0
        assert c["per_step_events"]["D1_misses"] == pytest.approx(c["D1_misses"] / 10)
        assert all("D1_misses" in t for t in c["top"])
        shares = [t["share"] for t in c["top"]]
        assert shares and shares == sorted(shares, reverse=True) and sum(shares) <= 1.0
    assert r["ratio_instructions_ours_per_liggghts"] == pytest.approx(r["ours"]["per_step"] / r["liggghts"]["per_step"])
    # Three runs, each printing its pairs in contact at start and end; near our count (ours holds
    # the facet contacts too, and the counted window is 20 steps on).
    contacts = r["liggghts"]["contacts_at_run_starts_and_ends"]
    assert len(contacts) == 6 and all(0.5 < c / r["scene"]["interactions"] < 1.5 for c in contacts)
    assert r["ours"]["collider_runs"] >= 0 and r["liggghts"]["neighbour_builds"] >= 0 and r["scene"]["spheres"] == 300
    for (t,) in (r["timing"], r["one_cpu_at_once"]):
        assert t["drummix_particle_steps_per_second"] > 0 and t["liggghts_particle_steps_per_second"] > 0
        assert t["ratio_ours_per_liggghts"] == pytest.approx(t["drummix_particle_steps_per_second"] / t["liggghts_particle_steps_per_second"])
    assert r["one_cpu_at_once"][0]["seconds"] >= 1
    assert r["provenance"]["command"].startswith("bench/count_vs_liggghts.py --state")


@pytest.mark.parametrize("argv,message", [(["--steps", "5"], "--steps 5: at least 10"),
                                          (["--warmup", "0"], "--warmup 0: at least 1"),
                                          (["--time-steps", "50"], "--time-steps 50: 0 (no timing) or at least 100"),
                                          (["--rounds", "0"], "--rounds 0: at least 1"),
                                          (["--concurrent-seconds", "0.5"], "--concurrent-seconds 0.5: 0 (not) or 1 to 3600 s"),
                                          ([], "no such file")])
def test_bad_arguments_are_refused_by_name(argv, message, capsys, tmp_path):
    with pytest.raises(SystemExit):
        cv.main(["--state", str(tmp_path / "none.yade"), *argv])
    assert message in capsys.readouterr().err


def test_a_scene_with_the_standard_rolling_model_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="rollingModel is 'standard'"):
        cv.liggghts_deck(dict(rolling_model="standard"), tmp_path, steps=10, warmup=1)


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
@pytest.mark.parametrize("sim", [[], cv.CACHE_SIM])
def test_annotate_reads_every_event_and_function(sim, tmp_path):
    """callgrind's own output of a short program, read back: the functions' own counts add up to
    the program's total for every event, to 1e-4 or 3 events (callgrind_annotate's lines can leave a
    few events out of its total: 2 of 131 525 instructions with the cache simulation, seen here;
    a line the parser missed would lose far more)."""
    dump = tmp_path / "cg.out"
    import subprocess
    subprocess.run(["valgrind", "--tool=callgrind", *sim, f"--callgrind-out-file={dump}", "/bin/true"], check=True,
                   capture_output=True)
    totals, counts = cv.annotate(dump)
    assert set(totals) == ({"Ir"} if not sim else {"Ir", "Dr", "Dw", "I1mr", "D1mr", "D1mw", "ILmr", "DLmr", "DLmw", "Bc", "Bcm", "Bi", "Bim"})
    for e, n in totals.items():
        assert sum(c[e] for c in counts.values()) == pytest.approx(n, rel=1e-4, abs=3), e
    assert totals["Ir"] > 10_000 and len(counts) > 10
    assert "_dl_start" in counts and not [f for f in counts if " [" in f or f.startswith(("./", "???:"))]
