"""VerletInteractionLoop against YADE's InteractionLoop on tiny scenes (cases/verlet_cases.py).

Each case builds a scene, runs it until contacts are forming and breaking, saves it with O.save,
and then runs it from that file once per loop variant. The plain variant is YADE's
InteractionLoop built from the same functor objects. The engine promises the same real contacts,
visited in the same container order by the same functors, so on one thread (the fixture runs
``-j1`` with OMP_NUM_THREADS=1) the two runs perform the same floating-point operations in the
same order. Comparisons are therefore exact (difference == 0.0), not approximate. The exact
comparison does catch a mere change of summation order: see
test_exact_comparison_sees_a_change_of_summation_order.

Scenes: "drum_periodic" is the paper preset (k = 4500 J/m^3, four baffles) shrunk to R = 70 mm,
L = 35 mm and 300 particles, axially periodic (scene.build's default); "drum_walls" is the same
drum with end caps (aperiodic); "box" is aperiodic: 300 polydisperse cohesive spheres
(r = 3.5 mm +- 30 %) falling into an open box of facets, with no masks, so facet-facet pairs are
listed, and with the spheres appended first, so every sphere-facet pair is swapped on its first
visit. Each is warmed for 1500 steps (the cloud is landing) and compared over 300 steps, during
which the collider runs 10-15 times and tens of contacts form and break."""
from __future__ import annotations

import numpy as np
import pytest

WARM, STEPS = 1500, 300


def runs(yade_case, scene, specs, **kw):
    r = yade_case("verlet_cases", "runs", scene=scene, warm=WARM, steps=STEPS, runs=list(specs), **kw)["runs"]
    for spec in specs:
        kind = spec.split("+")[0]
        assert r[spec]["loop"] == ("InteractionLoop" if kind == "plain" else "VerletInteractionLoop"), r[spec]["loop"]
    return r


def difference(a, b) -> float:
    """Largest |difference| over every body's position, velocity, angular velocity and
    orientation (particles and facets); inf if the sets of bodies differ."""
    A, B = np.array(a["bodies"]), np.array(b["bodies"])
    if A.shape != B.shape or not np.array_equal(A[:, 0], B[:, 0]):
        return float("inf")
    return float(np.abs(A - B).max())


def assert_identical(a, b):
    """Exact: bodies, each real contact's normal and shear force (ids and container order
    included), and the sums of normal forces (vector and magnitudes)."""
    assert difference(a, b) == 0.0
    assert a["n_real_end"] == b["n_real_end"]
    assert a["contacts"] == b["contacts"]
    assert a["fn_sum"] == b["fn_sum"]
    assert a["fn_abs"] == b["fn_abs"]
    assert a["iter"] == b["iter"] and a["time"] == b["time"]


def assert_verlet_path_used(v, plain):
    """The Verlet run did use its lists, so the comparison is not between two identical code
    paths. Potential contacts were checked against the position array and some were left out
    of the lists (counted each step after the loop). InteractionLoop would have visited every
    interaction, and the Verlet run visited fewer in full. The lists were rebuilt once per
    collider run, at least twice over the run. Contacts formed and broke in between."""
    c = v["counters"]
    assert c["steps"] == STEPS
    assert c["checked"] > 0 and c["max_skipped"] > 0, c
    assert c["visited"] < c["container"], c
    assert v["nRebuilds"] == v["collider_runs"] >= 2, (v["nRebuilds"], v["collider_runs"])
    assert plain["formed"] > 0 and plain["broken"] > 0, (plain["formed"], plain["broken"])
    assert plain["n_real_end"] > 100


# --- 1. trajectories ----------------------------------------------------------------------------
@pytest.mark.parametrize("scene", ["drum_periodic", "drum_walls", "box"])
def test_trajectory_is_bitwise_that_of_interaction_loop(yade_case, scene):
    """Over 300 steps from the same saved state, every body and every contact force are the
    same with VerletInteractionLoop as with InteractionLoop (exact, see the module docstring).
    This holds with the fused pass for real sphere-sphere and facet-sphere contacts (the default,
    where the build has it; both kinds are fused in every scene) and without it (fuse=False), with the fused contacts' objects moved into one block at
    each rebuild (compact, the default) and left where they are (compact=False). Where the build
    has the pass, the default run computed contacts in it, and the fuse=False run none. In the drums no facet-facet pair ever exists
    (masks 3/1, avoidSelfInteractionMask 2). The box has no masks, so it has some, which neither
    loop can handle. Contacts that began or ended between rebuilds were taken again by the lists
    (fused, or checked as candidates, from the next step on) in every Verlet run: the identity
    covers that path too."""
    r = runs(yade_case, scene, ["plain", "verlet", "verlet+nofuse", "verlet+nocompact"])
    plain, v, nofuse = r["plain"], r["verlet"], r["verlet+nofuse"]
    for run in (v, nofuse, r["verlet+nocompact"]):
        assert_identical(plain, run)
        assert_verlet_path_used(run, plain)
        assert run["nReclassified"] > 0, run["nReclassified"]
    if v["fuse"] is not None:
        assert v["fuse"] is True and nofuse["fuse"] is False
        assert v["counters"]["fused"] > 0 and nofuse["counters"]["fused"] == 0, (v["counters"], nofuse["counters"])
        assert 0 < v["counters"]["fused_facets"] < v["counters"]["fused"], v["counters"]
        assert nofuse["counters"]["fused_facets"] == 0, nofuse["counters"]
    assert v["pairs"] == plain["pairs"]
    if scene.startswith("drum"):
        assert "Facet-Facet" not in v["pairs"], v["pairs"]
    else:
        assert v["pairs"].get("Facet-Facet", 0) > 0, v["pairs"]


def test_trajectory_is_bitwise_that_of_interaction_loop_when_the_collider_sorts_every_run(yade_case):
    """GridCollider reorders O.interactions at every run (sortInterval 1): both loops visit the
    reordered container, so the Verlet path stays exactly InteractionLoop's. So does a run warmed
    up and started without sorting (the container in the order pairs came and went, the loop's
    block of contact objects in that order) that sorts from step 100 on: its lists follow the
    reordered container, with the contacts' objects in the block of the old order until more
    than an eighth are out of order (the values are exact copies either way)."""
    r = runs(yade_case, "drum_periodic", ["plain+sort1", "verlet+sort1"])
    plain, v = r["plain+sort1"], r["verlet+sort1"]
    assert_identical(plain, v)
    assert_verlet_path_used(v, plain)
    assert v["sorts"] == v["collider_runs"] >= 3, (v["sorts"], v["collider_runs"])
    unsorted = dict(collider_options={"sortInterval": 0})
    late = runs(yade_case, "drum_periodic", ["plain", "verlet"], between=[[100, dict(sort_interval=1)]], **unsorted)
    assert_identical(late["plain"], late["verlet"])
    assert late["verlet"]["sorts"] >= 2, late["verlet"]["sorts"]

# --- 2. energy ----------------------------------------------------------------------------------
@pytest.mark.parametrize("scene", ["drum_periodic", "box"])
def test_energy_ledger_is_bitwise_that_of_interaction_loop(yade_case, scene):
    """With O.trackEnergy on, every entry of O.energy after 300 steps is the same (exact, the
    same law calls in the same order). The ledger is not empty: the law's normal and tangential
    damping, friction, rolling dissipation and elastic and cohesive potentials, and the
    integrator's gravity work, are all non-zero."""
    r = runs(yade_case, scene, ["plain", "verlet"], energy=True)
    plain, v = r["plain"], r["verlet"]
    assert v["energy"] == plain["energy"]
    quiet = runs(yade_case, scene, ["plain", "verlet"], energy=True, count_every=0)  # (no PyRunner: steps on the records otherwise)
    assert quiet["verlet"]["energy"] == quiet["plain"]["energy"] and quiet["verlet"]["recordSteps"] == 0
    for key in ("normDampDissip", "tangDampDissip", "frictionDissip", "rollingDissip", "elastPotential",
                "cohesionPotential", "gravWork"):
        assert plain["energy"].get(key, 0.0) != 0.0, (key, plain["energy"])
    assert_identical(plain, v)
    assert_verlet_path_used(v, plain)


# --- 3. fallbacks -------------------------------------------------------------------------------
FALLBACKS = {
    "verlet_off": ("plain", "verlet_off"),  # verlet=False
    "collider_after": ("plain+collider_after", "verlet+collider_after"),  # no InsertionSortCollider before the loop
    "sorted": ("plain+sorted", "verlet+sorted"),  # loopOnSortedInteractions=True
    "callback": ("plain+callback", "verlet+callback"),  # callbacks=[SumIntrForcesCb()]
}


@pytest.mark.parametrize("mode", list(FALLBACKS))
def test_fallbacks_are_interaction_loop(yade_case, mode):
    """With verlet=False, with the collider placed after the loop, with loopOnSortedInteractions
    or with callbacks, the engine runs InteractionLoop's own loop. Its results are exactly those of
    InteractionLoop configured the same way. The Verlet path never ran: any step on it starts with
    a rebuild, and there were none (nRebuilds == 0), and nothing was checked against the position
    array."""
    ref, spec = FALLBACKS[mode]
    r = runs(yade_case, "box", [ref, spec])
    v = r[spec]
    assert v["nRebuilds"] == 0 and v["nChecked"] == 0 and v["counters"]["checked"] == 0, v["counters"]
    assert v["verlet"] is (mode != "verlet_off")
    if mode != "collider_after":  # there the counter sees the container after the collider has changed it
        assert v["counters"]["visited"] == v["counters"]["container"], v["counters"]
    assert_identical(r[ref], v)


def test_exact_comparison_sees_a_change_of_summation_order(yade_case):
    """The exact comparison is not blind. InteractionLoop with loopOnSortedInteractions visits the
    same contacts in another order. The forces on each body are then summed in another order, so
    the results differ, but only by rounding: bodies by more than 0 and less than 1e-6 (in m, m/s,
    rad/s), the total normal force by less than 1e-9 relative. A Verlet loop that changed the
    order of visits would fail the tests above."""
    r = runs(yade_case, "box", ["plain", "plain+sorted"])
    d = difference(r["plain"], r["plain+sorted"])
    assert 0.0 < d < 1e-6, d
    assert r["plain"]["fn_abs"] == pytest.approx(r["plain+sorted"]["fn_abs"], rel=1e-9)


def assert_between_runs_path(v, plain, count_every, runs):
    """With the per-step counter, the Verlet path was used (assert_verlet_path_used). Without it,
    every step but the first of each of the runs (O.run calls) was quiet."""
    if count_every:
        assert_verlet_path_used(v, plain)
    else:
        assert v["quietSteps"] == STEPS - runs, (v["quietSteps"], runs)
        assert v["counters"]["steps"] == 0


# --- 4. erasure from Python ---------------------------------------------------------------------
@pytest.mark.parametrize("count_every", [1, 0])
def test_erasing_interactions_between_runs_periodic(yade_case, count_every):
    """Periodic drum. After 100 steps, three real sphere-sphere contacts, two real sphere-facet
    contacts and three potential sphere-sphere pairs are erased with O.interactions.erase, which
    resets them in place without changing the container's size. After 200 steps the first three
    real contacts are erased again. Nothing crashes, and the results are exactly InteractionLoop's.
    Some erased contacts were real again at the end: the Verlet loop kept visiting the
    interactions Python had reset, and re-created them as InteractionLoop did. (Erasing bodies is
    tested aperiodic only. In this YADE, erasing the two particles with the most contacts after
    200 steps of this drum made InsertionSortCollider::insertionSortPeri hang about 12 steps
    later, with InteractionLoop too.) Also without the per-step counter (count_every=0), where
    the steps within a run are quiet (StepWatch) and the erasures land between runs."""
    plan = [[100, dict(contacts=3, facet_contacts=2, potential=3)], [200, dict(contacts=3)]]
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], between=plan, count_every=count_every)
    plain, v = r["plain"], r["verlet"]
    assert v["erased"] == plain["erased"]
    assert [len(e["interactions"]) for e in v["erased"]] == [8, 3]
    assert_identical(plain, v)
    assert v["reformed"] == plain["reformed"] > 0
    assert_between_runs_path(v, plain, count_every, runs=3)


@pytest.mark.parametrize("count_every", [1, 0])
def test_erasing_interactions_and_bodies_between_runs_aperiodic(yade_case, count_every):
    """Box. After 100 steps the same interactions as in the periodic test are erased. After 200
    steps the two particles with the most real contacts are erased with O.bodies.erase, which
    erases their interactions and reorders the container. Nothing crashes, and the results are
    exactly InteractionLoop's. The body erasure rebuilt the lists without a collider run: there is
    one more rebuild than collider runs (deterministic here, since the collider does not run at
    step 201). With and without the per-step counter, as above."""
    plan = [[100, dict(contacts=3, facet_contacts=2, potential=3)], [200, dict(bodies=2)]]
    r = runs(yade_case, "box", ["plain", "verlet"], between=plan, count_every=count_every)
    plain, v = r["plain"], r["verlet"]
    assert v["erased"] == plain["erased"]
    assert len(v["erased"][0]["interactions"]) == 8 and len(v["erased"][1]["bodies"]) == 2
    assert_identical(plain, v)
    erased_ids = set(v["erased"][1]["bodies"])
    assert not erased_ids & {row[0] for row in v["bodies"]}
    assert v["nRebuilds"] == v["collider_runs"] + 1, (v["nRebuilds"], v["collider_runs"])
    if count_every:
        assert v["counters"]["checked"] > 0 and v["counters"]["visited"] < v["counters"]["container"]
    else:
        assert_between_runs_path(v, plain, count_every, runs=3)


@pytest.mark.parametrize("count_every", [1, 0])
def test_rotations_blocked_and_bodies_frozen_between_runs(yade_case, count_every):
    """Periodic drum (rolling friction on: mu_r = 0.01). After 100 steps the two spheres with the
    most real contacts get blockedDOFs "XY" and the next two are made non-dynamic, from Python.
    The rolling pass after the loop reads each body's State and dynamic flag from the loop's
    arrays on the Verlet path (from the bodies on InteractionLoop's): it must see both changes at
    once (the bounded rolling torque of a partly blocked body is limited on its free axis only).
    Exactly InteractionLoop's results; and the physics: a blocked rotation keeps its spin to the
    last bit while the free one changes, a non-dynamic body keeps its velocity and spin. Both
    with and without the per-step counter (the change lands between runs: that step is not quiet)."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], between=[[100, dict(hold=2)]], count_every=count_every)
    plain, v = r["plain"], r["verlet"]
    held = v["erased"][0]["held"]
    assert held == plain["erased"][0]["held"]
    assert min(held["contacts"]) >= 3, held  # they touch others: the rolling pass has work on them
    assert_identical(plain, v)
    final = {row[0]: row for row in v["bodies"]}
    for j, *spin in held["spin"]:
        assert final[j][7:9] == spin[:2], (j, final[j][7:10], spin)
        assert final[j][9] != spin[2], (j, final[j][7:10], spin)
    for j, *motion in held["frozen"]:
        assert final[j][4:10] == motion, (j, final[j][4:10], motion)
    assert_between_runs_path(v, plain, count_every, runs=2)


# --- 5. no facet-facet pairs in the drum --------------------------------------------------------
def test_drum_lists_no_facet_facet_pairs(yade_case):
    """scene.build gives facets mask 3, particles mask 1 and the collider
    avoidSelfInteractionMask 2. After 50 steps, O.interactions.all(False) holds sphere-sphere and
    sphere-facet pairs and no facet-facet pair. The same drum with avoidSelfInteractionMask=0 has
    thousands of facet-facet pairs (neighbouring facets' bounds overlap), so the check can see
    them."""
    r = yade_case("verlet_cases", "pairs")
    assert r["masks"] == {"Facet": [3], "Sphere": [1]} and r["avoid"] == 2
    assert r["collider_runs"] >= 1
    assert "Facet-Facet" not in r["all"], r["all"]
    assert r["all"].get("Facet-Sphere", 0) > 0 and r["all"].get("Sphere-Sphere", 0) > 0, r["all"]
    control = yade_case("verlet_cases", "pairs", collider_options={"avoidSelfInteractionMask": 0})
    assert control["all"].get("Facet-Facet", 0) > 100, control["all"]
    assert control["all"]["Facet-Sphere"] == r["all"]["Facet-Sphere"]


# --- cases where a Verlet list could go wrong ---------------------------------------------------
def test_negative_interaction_detection_factor(yade_case):
    """YADE scripts set Ig2_Sphere_Sphere_ScGeom.interactionDetectionFactor = -1 after the first
    step (e.g. scripts/checks-and-tests/checks/checkThermalEngine.py). The functor squares it, so
    -1 acts as 1. Here it is set, in both runs, right after loading the box. The results must be
    exactly InteractionLoop's."""
    r = runs(yade_case, "box", ["plain", "verlet"], detection_factor=-1.0)
    assert_identical(r["plain"], r["verlet"])


@pytest.mark.parametrize("count_every", [1, 0])
def test_grow_particles_between_runs(yade_case, count_every):
    """utils.growParticles(1.04) after 100 steps (radius + 0.14 mm against a sweep of 0.875 mm).
    The results must be exactly InteractionLoop's."""
    r = runs(yade_case, "box", ["plain", "verlet"], between=[[100, dict(grow=1.04)]], count_every=count_every)
    assert_identical(r["plain"], r["verlet"])


def test_dead_collider(yade_case):
    """The collider is switched off (dead=True) after 100 steps. The results must be exactly
    InteractionLoop's."""
    r = runs(yade_case, "box", ["plain", "verlet"], between=[[100, dict(collider_dead=True)]])
    assert_identical(r["plain"], r["verlet"])


@pytest.mark.parametrize("count_every", [1, 0])
def test_sphere_moved_from_python_between_runs(yade_case, count_every):
    """A sphere moved 2 mm (over twice its sweep length) from Python between runs: the collider
    only notices after the next step's integration, while InteractionLoop already tests the
    existing potential pairs; the Verlet list must check every pair for that step. The results
    must be exactly InteractionLoop's."""
    r = runs(yade_case, "box", ["plain", "verlet"], between=[[100, dict(teleport=0.002)]], count_every=count_every)
    assert_identical(r["plain"], r["verlet"])
    # the move was seen: one list without skipping beyond the collider's own runs
    assert r["verlet"]["nRebuilds"] > r["verlet"]["collider_runs"], (r["verlet"]["nRebuilds"], r["verlet"]["collider_runs"])


@pytest.mark.parametrize("count_every", [1, 0])
def test_interactions_created_from_python_between_runs(yade_case, count_every):
    """utils.createInteraction on potential pairs replaces them at the container's end: its size
    stays, its order does not. The results must be exactly InteractionLoop's."""
    r = runs(yade_case, "box", ["plain", "verlet"], between=[[100, dict(create=3)]], count_every=count_every)
    assert_identical(r["plain"], r["verlet"])
    assert r["verlet"]["nRebuilds"] > r["verlet"]["collider_runs"], (r["verlet"]["nRebuilds"], r["verlet"]["collider_runs"])


def test_two_threads_agree_with_interaction_loop(tmp_path, yade_case):
    """With 2 OpenMP threads each thread sums its own forces (YADE's ForceContainer, and the
    fused pass's per-thread arrays, added to it after the loop), so the order of additions (and
    the last bits) may differ from InteractionLoop's; anything else would not. Tolerance 1e-12 m
    on positions after 300 steps of the periodic drum: summation-order differences start at
    ~1e-17 m (1e-16 of 0.1 m) and measured 2e-20 m here, whereas a contact missed or counted
    twice for a single step moves its spheres by ~F dt^2 / m, of order 1e-9 m or more. The
    lists are rebuilt by both threads, each over half of the container."""
    import json

    from conftest import CASES, run_yade_script
    out = tmp_path / "two.json"
    proc = run_yade_script(CASES / "verlet_cases.py", "runs", str(out),
                           json.dumps(dict(scene="drum_periodic", warm=WARM, steps=STEPS, runs=["plain", "verlet"])),
                           threads=2)
    assert proc.returncode == 0, proc.stderr[-3000:]
    r = json.loads(out.read_text())["runs"]
    A, B = np.array(r["plain"]["bodies"]), np.array(r["verlet"]["bodies"])
    assert A.shape == B.shape and np.array_equal(A[:, 0], B[:, 0])
    assert float(np.abs(A[:, 1:4] - B[:, 1:4]).max()) < 1e-12
    c = r["verlet"]["counters"]
    assert c["fused"] > 0 and c["checked"] > 0  # the Verlet path ran
    # Its rebuilds split the container between the threads (VerletInteractionLoop::rebuild does
    # from 1024 interactions on); the lists they join are those of one thread: the same entries
    # fused, checked, visited and left out at every step as in a one-thread run (a potential
    # contact lost from a range changes `checked` or `max_skipped` without moving a sphere). Exact:
    # the trajectories differ by ~1e-20 m, and no pair of this run lies that close to its reach.
    assert c["container"] / c["steps"] > 1024, c
    one = runs(yade_case, "drum_periodic", ["verlet"])["verlet"]["counters"]
    assert one == c


# --- 6. quiet steps ----------------------------------------------------------------------------
@pytest.mark.parametrize("scene", ["drum_periodic", "box"])
def test_quiet_steps_are_bitwise_interaction_loop(yade_case, scene):
    """Without the per-step counter (a PyRunner), each step of a run but its first follows the
    previous one with only engines StepWatch knows in between: the loop then does not compare the
    container with its list, check fused contacts for resets or read the bodies' flags and objects
    again, and in the drum (LeanNewtonIntegrator) takes the bodies' motions from the integrator.
    The results are exactly InteractionLoop's. Counts: quietSteps = STEPS - 1 (O.run starts a new
    run thread); motionSteps = the quiet steps without a collider run (then the list is rebuilt
    and every body read), in the drum only (the box has NewtonIntegrator, which publishes none);
    the lean integrator's quiet steps are STEPS - 1 next to either loop."""
    r = runs(yade_case, scene, ["plain", "verlet"], count_every=0)
    plain, v = r["plain"], r["verlet"]
    assert_identical(plain, v)
    assert v["quietSteps"] == STEPS - 1, v["quietSteps"]
    if scene == "drum_periodic":
        assert v["integrator"] == "LeanNewtonIntegrator"
        assert 0 <= STEPS - 1 - v["collider_runs"] <= v["motionSteps"] <= STEPS - v["collider_runs"], (v["motionSteps"], v["collider_runs"])
        assert plain["integrator_quiet"] == v["integrator_quiet"] == STEPS - 1
    else:
        assert v["integrator"] == "NewtonIntegrator" and v["motionSteps"] == 0


@pytest.mark.parametrize("change", [{"kick": 37}, {"translate": 0.05}])
def test_changes_within_a_run_end_quiet_steps(yade_case, change):
    """Bodies changed within a run: a PyRunner (after the integrator) kicking a sphere's velocity
    and spin every 37 steps, or a TranslationEngine (unknown to StepWatch) driving a sphere. The
    step after each firing of the PyRunner is not quiet, and no step is with the unknown engine;
    the results are exactly InteractionLoop's. The changes matter: without them the run ends
    more than 1e-6 (m, m/s, rad/s) elsewhere, so a loop that kept the integrator's motions over
    them would fail the comparison."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet", "verlet+again"], count_every=0, **change)
    plain, v = r["plain"], r["verlet"]
    assert_identical(plain, v)
    if "kick" in change:
        firings = STEPS // 37
        assert 0 < v["quietSteps"] <= STEPS - 1 - firings, v["quietSteps"]
    else:
        assert v["quietSteps"] == 0 and v["motionSteps"] == 0 and v["integrator_quiet"] == 0
    control = runs(yade_case, "drum_periodic", ["verlet"], count_every=0)["verlet"]
    assert difference(control, v) > 1e-6


def test_forces_from_python_are_added_to_the_contacts(yade_case):
    """O.forces.addF/addT from a PyRunner every step before the loop and permanent forces on
    another sphere. On one thread the law adds straight into the container's summed arrays and
    these come in at sync(), after it: the two pushed bodies sum their forces in another order
    than InteractionLoop (push first there), which is documented as last-bit noise; it grows to
    at most ~1e-10 (m, m/s, rad/s) over the run here, so 1e-8 bounds it. A force lost or counted
    twice would move the bodies by more than 1e-6, as the run without the forces shows."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], count_every=0, push=True)
    assert difference(r["plain"], r["verlet"]) < 1e-8
    assert r["plain"]["n_real_end"] == r["verlet"]["n_real_end"]
    control = runs(yade_case, "drum_periodic", ["verlet"], count_every=0)["verlet"]
    assert difference(control, r["verlet"]) > 1e-6


def test_states_replaced_within_a_run(yade_case):
    """Every body's State replaced from Python (same values) every 37 steps: the step after is
    not quiet, the loop takes the new States without a rebuild, LeanNewtonIntegrator moves them
    into a new block (one compaction at the start, one after each replacement) and withholds its
    motion for a step, since the loop's cached State pointers are then gone. The results are
    exactly InteractionLoop's, and exactly those of a run without the replacements."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], count_every=0, restate=37)
    plain, v = r["plain"], r["verlet"]
    assert_identical(plain, v)
    firings = 1 + (STEPS - 1) // 37  # the PyRunner's last run starts at iteration 0: it fires at once
    assert v["integrator_compactions"] == plain["integrator_compactions"] == 1 + firings, v["integrator_compactions"]
    assert 0 < v["motionSteps"] and 0 < v["quietSteps"] <= STEPS - 1 - firings, (v["motionSteps"], v["quietSteps"])
    control = runs(yade_case, "drum_periodic", ["verlet"], count_every=0)["verlet"]
    assert_identical(control, v)


def test_steps_from_python_are_never_quiet(yade_case):
    """O.step() from Python (here 300 of them, with a sphere moved 2 mm after 100): Python may run
    between any two steps, so none is quiet; the results are exactly InteractionLoop's."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], count_every=0, stepwise=True,
             between=[[100, dict(teleport=0.002)]])
    plain, v = r["plain"], r["verlet"]
    assert_identical(plain, v)
    assert v["quietSteps"] == 0 and v["motionSteps"] == 0 and v["integrator_quiet"] == 0


@pytest.mark.parametrize("compact", [True, False])
def test_compact_moves_fused_contacts_objects(yade_case, compact):
    """compact=True (the default) gives the fused contacts new geometry and physics objects when
    the block is made again (at a rebuild once more than an eighth of the fused contacts' objects
    are new), as the docstring warns: a Python handle to i.phys taken before that no longer
    follows the contact, while the interaction's own phys does (and the values were copied
    exactly: the trajectory test compares compact and compact=False runs bitwise). With
    compact=False the handle stays the contact's. Contacts still alive after >= 2 collider runs
    (and, with compact, a new block) are compared; their normal force changes between steps, so
    a stale handle shows. Rebuilds outnumber new blocks: most rebuilds keep the block."""
    r = yade_case("verlet_cases", "handles", scene="drum_periodic", warm=WARM, compact=compact)
    assert r["collider_runs"] >= 2 and r["alive"] > 20, r
    if compact:
        assert r["compactions"] >= 1 and r["stale"] == r["alive"], r
    else:
        assert r["compactions"] == 0 and r["stale"] == 0, r


@pytest.mark.parametrize("target", ["sphere", "facet", "facet_periodic"])
def test_a_contact_that_forms_and_ends_between_rebuilds_is_fused_then_checked(yade_case, target):
    """One contact forms, lasts and ends while the collider never runs again (one rebuild). The
    step it forms it is visited in full (the functors make it); from the next step on it is in
    the fused pass (nothing visited in full); the step after it ends it is a candidate again,
    checked against the position array (sphere) or by the facet geometry (facet), and never
    visited in full. The facet pair starts with the sphere as id1, so its first visit swaps it
    and it is then taken as a facet candidate (facet_periodic: across the periodic cell's face,
    with a non-zero cellDist that the swap negates). Trajectories bitwise those of InteractionLoop, also
    in one O.run (quiet steps). Fails if the lists keep such entries in full visits until the next
    rebuild (the code before reclassify)."""
    r = yade_case("verlet_cases", "pair", target=target)
    plain, v, quiet = r["plain"], r["verlet"], r["verlet+quiet"]
    for run in (v, quiet):
        assert run["bodies"] == plain["bodies"] and run["contacts"] == plain["contacts"]
        assert run["collider_runs"] == plain["collider_runs"] == 1 and run["rebuilds"] == 1
    assert quiet["quiet"] > 0
    steps = v["per_step"]
    real = [k for k, s in enumerate(steps) if s["real"]]
    assert real and real[-1] < len(steps) - 5, "the contact must form and end within the run"
    first, last = real[0], real[-1]
    assert last - first >= 5, (first, last)
    assert steps[first]["visited"] == 1
    for s in steps[first + 1:last + 2]:  # the contact's steps, and the one in which it ends
        assert s["fused"] == 1 and s["visited"] == 0, s
        assert s["facets"] == (0 if target == "sphere" else 1), s
    for s in steps[last + 2:]:
        assert s["fused"] == 0 and s["visited"] == 0 and s["checked"] == 1, s
    # Made real, ended (and for the facet the swap of its first visit): each taken again once.
    assert v["reclassified"] == quiet["reclassified"] == (2 if target == "sphere" else 3), v["reclassified"]
    if target == "facet_periodic":
        assert v["cell_dists"] == plain["cell_dists"] and any(any(c) for c in v["cell_dists"]), v["cell_dists"]


def test_a_detection_factor_above_one_between_rebuilds(yade_case):
    """With interactionDetectionFactor 1.2 the functor makes the geometry before the spheres
    touch and the law (no cohesion) ends it again in the same step, step after step, until they
    touch: each time the entry is taken again (a candidate in reach, made, ended). Bitwise
    InteractionLoop, stepwise and quiet; far more entries taken again than with factor 1 (2)."""
    r = yade_case("verlet_cases", "pair", target="sphere", factor=1.2)
    plain, v, quiet = r["plain"], r["verlet"], r["verlet+quiet"]
    for run in (v, quiet):
        assert run["bodies"] == plain["bodies"] and run["contacts"] == plain["contacts"]
        assert run["rebuilds"] == 1
    assert v["reclassified"] == quiet["reclassified"] > 4, v["reclassified"]
    assert any(s["fused"] == 1 for s in v["per_step"])


# --- 7. the compact state ---------------------------------------------------------------------
@pytest.mark.parametrize("scene", ["drum_periodic", "drum_walls", "box"])
def test_steps_on_the_records_are_bitwise_those_on_the_objects(yade_case, scene):
    """Without a PyRunner, a quiet step without a collider run, other than the last two of the
    O.run (after which Python reads), runs the fused contacts on their compact records
    (compactState, the default), where LeanNewtonIntegrator follows the loop (the drums; it puts
    the records back after an O.pause()); the box has YADE's NewtonIntegrator, so none does. The
    run is exactly InteractionLoop's and that of compactState=False (no step on the records), and
    so is everything a script reads of every contact at the end (forces, law outputs, spring,
    geometry: one digest of their bits), so the objects were brought up to date. Counts in the
    drums: more than half of the 300 steps on the records (the collider runs 10-15 times), at
    most STEPS - 3 (the first step is not quiet, the last two are seen); with syncInterval 5 at
    most 5 in a row, so at most 5/6 of them, and fewer than with the default of 100. No step found
    the objects older than the records (lateFlushes)."""
    r = runs(yade_case, scene, ["plain", "verlet", "verlet+norecords", "verlet+sync5"], count_every=0)
    plain, v, off, s5 = r["plain"], r["verlet"], r["verlet+norecords"], r["verlet+sync5"]
    for other in (v, off, s5):
        assert_identical(plain, other)
        assert other["outputs"] == plain["outputs"], other["spec"]
        assert other["lateFlushes"] == 0, other["spec"]
    assert off["recordSteps"] == 0
    if scene == "box":
        assert v["integrator"] == "NewtonIntegrator" and v["recordSteps"] == s5["recordSteps"] == 0
        return
    assert STEPS // 2 < v["recordSteps"] <= STEPS - 3, (v["recordSteps"], v["collider_runs"])
    assert s5["recordSteps"] <= 5 * STEPS // 6 and s5["recordSteps"] < v["recordSteps"], (s5["recordSteps"], v["recordSteps"])


@pytest.mark.parametrize("probe,first", [({"iterPeriod": 7}, False), ({"iterPeriod": 7}, True), ({"virtPeriodSteps": 7.5}, False),
                                         ({"virtPeriodSteps": 7.5}, True)])
def test_a_script_reading_contacts_mid_run_sees_the_plain_values(yade_case, probe, first):
    """A PyRunner reading every value of every real contact (one digest of their bits) every 7
    steps, or every 7.5 time steps of simulated time, after the integrator or first of all
    engines (it then reads what the step before left, so the loop must foresee it a step ahead):
    StepWatch.unseen foresees each firing, so the steps just before it write the objects, and
    the PyRunner sees at every firing exactly what it sees with InteractionLoop (same
    iterations, same bits). Between firings the loop still runs on the records (at least a fifth
    of the steps), and no step found the objects older than the records."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], count_every=0, probe=probe, probe_first=first)
    plain, v = r["plain"], r["verlet"]
    assert len(plain["probes"]) >= STEPS // 9 and v["probes"] == plain["probes"]
    assert_identical(plain, v)
    assert v["recordSteps"] > STEPS // 5 and v["lateFlushes"] == 0, (v["recordSteps"], v["lateFlushes"])


@pytest.mark.parametrize("probe", [{"realPeriod": 1e6}, {"iterPeriod": 1, "nDo": 2}])
def test_periodic_engines_by_wall_clock_or_done_with(yade_case, probe):
    """A PyRunner with a wall-clock period (here one that never comes) could fire in any step:
    no step runs on the records. One whose nDo runs are used up (a PyRunner runs at its first
    call, then every step here, until nDo = 2) never fires again: the steps after it do.
    Either way every contact value is InteractionLoop's at the end."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], count_every=0, probe=probe)
    plain, v = r["plain"], r["verlet"]
    assert_identical(plain, v)
    assert v["outputs"] == plain["outputs"] and v["probes"] == plain["probes"]
    if "realPeriod" in probe:
        assert v["recordSteps"] == 0 and v["probes"] == []
    else:
        assert len(v["probes"]) == 2 and v["recordSteps"] > STEPS // 2, (v["probes"], v["recordSteps"])


def test_contacts_kept_by_never_erase(yade_case):
    """neverErase: a contact whose overlap ends stays real, every output zeroed in each such step
    (forces, stiffnesses, the law's elastic, damping and cohesive forces, isSliding, patchOwner).
    Contacts that ended during steps on the records then show the same values as with
    InteractionLoop (a step on a record writes no output, so an output left unwritten by the
    zero-overlap branch would keep an older value than the plain path's). More interactions stay
    real at the end than without neverErase."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], count_every=0, never_erase=True)
    plain, v = r["plain"], r["verlet"]
    assert_identical(plain, v)
    assert v["outputs"] == plain["outputs"] and v["recordSteps"] > STEPS // 2
    control = runs(yade_case, "drum_periodic", ["plain"], count_every=0)["plain"]
    assert plain["n_real_end"] > control["n_real_end"], (plain["n_real_end"], control["n_real_end"])


def test_a_run_ended_by_stop_at_time_writes_the_objects(yade_case):
    """The run ends by O.stopAtTime (after 300 steps) instead of O.run(300): its last two steps
    are foreseen as such and write the objects, so every value of every contact is then exactly
    InteractionLoop's; the steps before ran on the records."""
    r = runs(yade_case, "drum_periodic", ["plain", "verlet"], count_every=0, by_time=True)
    plain, v = r["plain"], r["verlet"]
    assert_identical(plain, v)
    assert v["outputs"] == plain["outputs"] and v["recordSteps"] > STEPS // 2 and v["lateFlushes"] == 0


def test_a_pause_within_a_step_on_the_records(yade_case):
    """O.pause() from Python up to 20 times while the drum runs (1-5 ms each time, drawn with a
    fixed seed, wherever the run is; at least 10 times): a pause that comes after the loop's step
    began ends the run after a step on the records, and LeanNewtonIntegrator's end of that step
    puts the records into the objects, before Python can read or save them: seen as lateFlushes
    grown before the next O.run (the next run's first step would also put them back, later).
    Most of a step's time lies there (the loop's pass and the integrator; in a trial 18 of 20
    pauses did), so none of 10 doing so would point to a broken flush. The run then goes on to 20000 steps from the start (room for 20 pauses on a far
    faster machine): exactly InteractionLoop's in one run, bodies, contacts and every contact value."""
    r = yade_case("verlet_cases", "pause", scene="drum_periodic", warm=WARM, steps=20000, cycles=20)
    plain, v = r["plain"], r["verlet"]
    assert v["iter"] == plain["iter"] and v["cycles"] >= 10, (v["iter"], plain["iter"], v["cycles"])
    assert difference(plain, v) == 0.0 and v["contacts"] == plain["contacts"] and v["outputs"] == plain["outputs"]
    assert v["lateFlushes"] >= v["flushed_in_step"] > 0 and v["recordSteps"] > 0, (
        v["lateFlushes"], v["flushed_in_step"], v["recordSteps"], v["cycles"], v.get("steps_per_cycle"))


def test_sync_interval_out_of_range_is_refused_by_name(yade_case):
    assert yade_case("verlet_cases", "sync_interval", value=0)["error"] == "ValueError: VerletInteractionLoop.syncInterval=0 (allowed: >= 1 steps)"
    assert yade_case("verlet_cases", "sync_interval", value=1)["error"] is None
