"""GridCollider against YADE's InsertionSortCollider on tiny scenes (cases/collider_cases.py).

The scenes are the Verlet tests': a 300-particle paper drum (periodic and aperiodic) warmed for
1500 steps while the cloud lands in the turning drum, and an open box of facets with
polydisperse spheres and no masks (so facet-facet pairs are listed too)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import CASES, run_yade_script

WARM = 1500


def as_set(rows):
    return {tuple(r[:5]) for r in rows}


@pytest.mark.parametrize("scene,length", [("drum_periodic", 0.035), ("drum_periodic", 0.06), ("drum", 0.035), ("box", None)])
def test_pairs_are_those_of_insertion_sort_collider(yade_case, scene, length):
    """From one flowing state, one run of each collider leaves exactly the same interactions:
    the same pairs with the same cellDist (periodic image), real ones included. (But for exact
    ties: the box's facets are flat along an axis, and InsertionSortCollider, sorting equal
    coordinates in some order, misses some of the pairs of coplanar facets whose bounds touch;
    the grid, testing min <= max as InsertionSortCollider's own overlap test does, lists them.
    Facet-facet pairs have no functor and never become contacts.) The scene has
    hundreds of potential pairs besides the real ones, and sphere-facet pairs (the facets are the
    grid's large bodies, tested against the cells they cover); the box has facet-facet pairs
    (large against large). A collider that missed a neighbouring cell, an image across the
    period or a large body's cell would fail here. The 35 mm drum has 2 cells along its axis
    (images left to the exact test), the 60 mm one 6 (the cells across the period searched with
    their shift)."""
    r = yade_case("collider_cases", "pairs", scene=scene, warm=WARM, **({} if length is None else dict(length=length)))
    isc, grid = as_set(r["insertion"]), as_set(r["grid"])
    assert isc <= grid, sorted(isc - grid)[:5]
    facets = set(r["facets"])
    extra = grid - isc
    assert all(a in facets and b in facets for a, b, *_ in extra), sorted(extra)[:5]
    if scene != "box":
        assert not extra, sorted(extra)[:5]
    real = sum(1 for x in r["grid"] if x[5])
    assert real > 100 and len(grid) > real + 100, (real, len(grid))
    assert r["shapes"].get("Facet-Sphere", 0) > 20, r["shapes"]
    assert r["grid_stats"]["nLarge"] > 0, r["grid_stats"]
    if scene == "box":
        assert r["shapes"].get("Facet-Facet", 0) > 0, r["shapes"]
    if scene == "drum_periodic":
        assert any(x[2:5] != [0, 0, 0] and not x[5] for x in r["grid"]), "no potential pair across the period"
        assert r["grid_stats"]["gridSize"][1] == (2 if length < 0.05 else 6), r["grid_stats"]


def test_same_container_order_for_one_and_two_threads(tmp_path):
    """The grid is searched in parallel, but interactions are created in one order (the chunks
    of cells, then those of large bodies, each in turn, whichever thread took them): from the
    same saved state one run with one
    thread and one with two leave the container in the same order, so a drum run's results do
    not depend on the thread count through the collider."""
    state = tmp_path / "state.yade.gz"
    out = tmp_path / "save.json"
    p = run_yade_script(CASES / "collider_cases.py", "save", str(out), json.dumps(dict(scene="drum_periodic", warm=WARM, path=str(state))))
    assert p.returncode == 0, p.stderr[-3000:]
    orders = []
    for threads in (1, 2):
        o = tmp_path / f"one-{threads}.json"
        p = run_yade_script(CASES / "collider_cases.py", "one_run", str(o), json.dumps(dict(path=str(state))), threads=threads)
        assert p.returncode == 0, p.stderr[-3000:]
        orders.append(json.loads(o.read_text())["pairs"])
    assert len(orders[0]) > 500
    assert orders[0] == orders[1]


def test_trajectory_is_insertion_sort_colliders_to_rounding(yade_case):
    """300 steps of the flowing periodic drum from one state with each collider (the drum's own
    Verlet loop and lean integrator). The same pairs are created in another order, so each
    body's forces are summed in another order: the runs differ by rounding, which the contacts
    amplify over the steps. Bound: 1e-6 (m, m/s, rad/s), as for the loop's own change of
    summation order in test_verlet_loop (measured here: 7e-11, in the spins; positions 6e-17);
    a missed or extra contact moves a 7 mm particle by far more. The same contacts are real at
    the end, and the colliders ran equally often (both re-run when a body may have left its
    bounds)."""
    r = yade_case("collider_cases", "trajectory", scene="drum_periodic", warm=WARM, steps=300)
    a, b = np.array(r["insertion"]["bodies"]), np.array(r["grid"]["bodies"])
    assert a.shape == b.shape and a.shape[0] > 300
    d = float(np.abs(a - b).max())
    assert d < 1e-6, d
    assert r["grid"]["pairs"] == r["insertion"]["pairs"]
    assert r["grid"]["runs"] == r["insertion"]["runs"] > 3, (r["grid"]["runs"], r["insertion"]["runs"])


def test_strides_run_the_collider_only_when_needed(yade_case):
    """With verletDist set (a quarter of the particle radius in drum scenes) the collider found
    the lean integrator and runs only when a body may have left its bounds: a few times in 300
    steps, not every step. Clearing O.interactions, adding a body and setting doSort each make it
    run at the next step, and the contacts are found again after clearing. With verletDist = 0
    there are no strides: it runs every step."""
    r = yade_case("collider_cases", "strides", scene="drum_periodic", warm=WARM, steps=300)
    assert r["strideActive"] and r["verletDist"] > 0 and r["newton"] == "LeanNewtonIntegrator", r
    assert 3 <= r["runs"] <= 100, r
    assert r["after_clear"] == 1 and r["real_after_clear"] > 0.9 * r["real"], r
    assert r["after_append"] == 1, r
    assert r["after_doSort"] >= 1, r
    assert r["no_stride_runs"] == 20 and not r["no_stride_active"], r


def test_a_raised_sweep_cap_runs_the_collider_less_and_finds_the_same_contacts(yade_case):
    """maxSweepFactor lets the fastest bodies keep the sweep targetInterv asks for instead of
    verletDist: in the drum while its cloud lands (800 steps in: fast bodies) the collider runs at
    least a third less often with a cap of 4 than with 1 (YADE's), the sweeps in use go beyond
    verletDist but never past 4 verletDist nor below minSweepDistFactor (the drum scenes': 0.5) of it (and not at
    the first run after a load, where YADE's dispatcher would give every body the cap), and the
    trajectory is the same to rounding (bound 1e-6 as in the collider comparison above: other
    potential pairs, so another summation order; a missed contact would move a particle by far
    more) with the same real contacts. Measured (with the floor then, 0.1): 29 runs against 12, sweeps up to 3.6 verletDist,
    bodies to 3e-10. A factor below 1 is refused, naming it."""
    r = yade_case("collider_cases", "sweep_cap", scene="drum_periodic", warm=800, steps=600, factors=[1, 4])
    one, four = r["1"], r["4"]
    vd = one["verletDist"]
    assert one["targetInterv"] > 0
    assert one["sweep_max"] <= vd * (1 + 1e-12)
    assert vd < four["sweep_max"] <= 4 * vd * (1 + 1e-12), (four["sweep_max"], vd)
    floor = four["minSweepDistFactor"]
    assert floor == one["minSweepDistFactor"] == 0.5
    assert floor * vd * (1 - 1e-12) <= four["sweep_min"] < 4 * floor * vd  # the floor kept (not scaled with the cap)
    assert four["first_sweep_max"] <= vd * (1 + 1e-12)  # the first run after a load: not every body at the cap
    assert four["runs"] <= 2 / 3 * one["runs"] and one["runs"] >= 6, (one["runs"], four["runs"])
    d = float(np.abs(np.array(one["bodies"]) - np.array(four["bodies"])).max())
    assert d < 1e-6, d
    assert one["pairs"] == four["pairs"]
    assert "maxSweepFactor=0.5" in r["error"] and "allowed" in r["error"], r["error"]


def test_sorting_puts_the_container_in_the_grids_order(yade_case):
    """With sortInterval 1 every run leaves O.interactions ordered by the cell of each pair's
    binned body (the collider's arithmetic and binning rule repeated from the bounds of its last
    run: exact, the same double operations; the count of large bodies checks the rule), pairs of
    two large bodies last; without sorting it is not (new pairs come last,
    erased places take the last). The container stays consistent (each interaction found by its
    ids, none twice) through runs that erased pairs after sorting, which move the last
    interaction into the erased place by its back-reference. The trajectory agrees with the
    unsorted run's to rounding (bound 1e-6 m, m/s, rad/s, as in the collider comparison above:
    the same contacts summed in another order; a lost or duplicated contact moves a particle
    far more) with the same real contacts. A negative interval is refused, naming it."""
    r = yade_case("collider_cases", "sort", scene="drum_periodic", warm=WARM, steps=300)
    s, u = r["1"], r["0"]
    assert s["runs"] == s["sorts"] >= 3 and u["sorts"] == 0, (s["runs"], s["sorts"], u["sorts"])
    assert s["erased"] > 0, s["erased"]
    assert s["consistent"] and u["consistent"]
    assert s["nLarge"] == s["large"] > 0, (s["nLarge"], s["large"])
    keys = s["keys"]
    assert len(keys) > 500 and keys == sorted(keys), [k for k, (a, b) in enumerate(zip(keys, keys[1:])) if b < a][:5]
    assert u["keys"] != sorted(u["keys"])
    d = float(np.abs(np.array(s["bodies"]) - np.array(u["bodies"])).max())
    assert d < 1e-6, d
    assert s["pairs"] == u["pairs"]
    assert "sortInterval=-1" in r["error"] and "allowed" in r["error"], r["error"]


def test_sheared_cell_is_refused(yade_case):
    """A sheared periodic cell is refused at the first run with a message naming what is allowed."""
    r = yade_case("collider_cases", "sheared", n=50)
    assert r["error"] and "GridCollider" in r["error"] and "sheared" in r["error"] and "allowed" in r["error"], r


def test_bounds_over_half_the_period(yade_case):
    """A sphere whose bounds span over half the periodic cell: refused (body id, its length, the
    allowed length, the flag that lifts it), as InsertionSortCollider refuses it when it checks
    a pair whose second body is that large (GridCollider refuses any such body, whatever its id,
    before it looks for pairs); with
    allowBiggerThanPeriod both colliders accept it and list the same pair with the small sphere
    that touches it across the cell's boundary."""
    r = yade_case("collider_cases", "big_body", radius=0.3, allow=False)
    err = r["GridCollider"]["error"]
    assert err and "body 1" in err and "0.6" in err and "0.5 m" in err and "allowBiggerThanPeriod" in err, err
    assert r["InsertionSortCollider"]["error"], r
    r = yade_case("collider_cases", "big_body", radius=0.3, allow=True)
    assert r["GridCollider"]["error"] is None, r
    assert as_set(r["GridCollider"]["pairs"]) == as_set(r["InsertionSortCollider"]["pairs"]) and len(r["GridCollider"]["pairs"]) == 1, r
    r = yade_case("collider_cases", "big_body", radius=0.2, allow=False)  # within half the cell: the pair across the boundary
    assert as_set(r["GridCollider"]["pairs"]) == as_set(r["InsertionSortCollider"]["pairs"]) and len(r["GridCollider"]["pairs"]) == 1, r


def test_swap_collider_carries_the_grids_own_settings(yade_case):
    """A grid replacing a grid keeps maxSweepFactor and sortInterval (before the fix it took the
    defaults, 1 and 8, silently); a grid after an InsertionSortCollider, which has neither, takes
    the defaults; the shared settings (verletDist) go along every time."""
    r = yade_case("collider_cases", "swap", maxSweepFactor=2.5, sortInterval=3)
    assert [x["cls"] for x in r] == ["GridCollider", "InsertionSortCollider", "GridCollider"], r
    assert all(x["verletDist"] == 0.002 for x in r), r
    assert (r[0]["maxSweepFactor"], r[0]["sortInterval"]) == (2.5, 3), r
    assert (r[2]["maxSweepFactor"], r[2]["sortInterval"]) == (1.0, 8), r


def test_scene_collider_choice_is_checked():
    """scene.build and scene.swap_collider refuse an unknown collider before anything runs."""
    from drummix import scene
    from drummix.presets import paper_preset
    with pytest.raises(ValueError, match=r"collider='sort' \(allowed: grid, insertion\)"):
        scene.build(paper_preset(4500.0), collider="sort")
    with pytest.raises(ValueError, match=r"collider='sort' \(allowed: grid, insertion\)"):
        scene.swap_collider("sort")
