"""LeanNewtonIntegrator moves every body exactly as NewtonIntegrator does (the same arithmetic
in the same order, so the comparison is exact, == 0.0) wherever its lean loop applies, and
hands the step to NewtonIntegrator wherever it does not. Tiny periodic drum (200 particles,
96-segment facets turning), 200 steps from one saved state."""
import numpy as np
import pytest


def compare(yade_case, **p):
    return yade_case("integrator_cases", "compare", **p)


def assert_same(r):
    a, b = np.array(r["newton"]["bodies"]), np.array(r["lean"]["bodies"])
    assert a.shape == b.shape and a.shape[0] > 200
    assert float(np.abs(a - b).max()) == 0.0
    assert r["newton"]["collider_runs"] == r["lean"]["collider_runs"] > 0  # the displacement flag agrees
    assert r["newton"]["maxVelocitySq"] == r["lean"]["maxVelocitySq"]


@pytest.mark.parametrize("attrs", [{}, {"damping": 0.3}, {"damping": 0.3, "dampGravity": False}])
def test_lean_loop_is_bitwise_newton(yade_case, attrs):
    """Default drum (damping 0), Cundall damping, and damping with gravity left undamped. One
    O.run: every step but the first is quiet (StepWatch), so the per-body values (mass, inertia,
    blocked DOFs) and the bounds come from the engine's own array, the bounds read again after
    each collider run; the collider runs (triggered by the displacement flag) are the same."""
    r = compare(yade_case, attrs=attrs)
    assert_same(r)
    assert r["lean"]["lean_steps"] == 200 and r["lean"]["full_steps"] == 0
    assert r["lean"]["quiet_steps"] == 199


def test_lean_loop_in_a_deforming_cell(yade_case):
    """The drum's periodic cell sheared and compressed slowly (velGrad set before the saved state):
    NewtonIntegrator's homogeneous-deformation terms (velGrad * vel, dVelGrad * pos, the spin) are
    no longer zeros and the lean loop must add them as it does; they move the bodies measurably.
    (With InsertionSortCollider: GridCollider refuses sheared cells.)"""
    grad = [0.0, 0.0, 0.05, 0.0, -0.02, 0.0, 0.0, 0.0, 0.0]
    r = compare(yade_case, velGrad=grad, collider="insertion")
    assert_same(r)
    assert r["lean"]["lean_steps"] == 200
    still = compare(yade_case, collider="insertion")
    assert float(np.abs(np.array(still["lean"]["bodies"]) - np.array(r["lean"]["bodies"])).max()) > 1e-9


def test_lean_loop_with_blocked_dofs(yade_case):
    """Particles with translations in x and z and all rotations blocked (axis by axis)."""
    r = compare(yade_case, blocked="xzXYZ")
    assert_same(r)
    assert r["lean"]["lean_steps"] == 200


@pytest.mark.parametrize("change", [{"trackEnergy": True}, {"aspherical": True}])
def test_outside_the_lean_loop_newton_takes_the_step(yade_case, change):
    """Energy tracing and an aspherical body (exactAsphericalRot on) are NewtonIntegrator's:
    every step goes to it, with its results (and, with tracing, its energy ledger)."""
    r = compare(yade_case, **change)
    assert_same(r)
    assert r["lean"]["lean_steps"] == 0 and r["lean"]["full_steps"] == 200
    if change.get("trackEnergy"):
        assert r["lean"]["energy"] == r["newton"]["energy"] and "kinetic" in r["lean"]["energy"]


@pytest.mark.parametrize("how", [{}, {"python_states": True}, {"python_states": True, "step": True}, {"load": True}])
def test_states_are_moved_into_one_block_unseen(yade_case, how):
    """compactStates: the first (not quiet) step copies every State only its body holds into
    one block. States built by scene.build, made in Python (held through their Python objects,
    released under the GIL; also from O.step in the main thread) and loaded from a file. What
    must not show: every attribute of a sphere carrying unusual values in all of them (all DOFs
    blocked, so none may change) is the same after, exactly; a State held from Python during the
    run is left in place and sees its body move (it is still the body's State)."""
    r = yade_case("integrator_cases", "states", **how)
    assert r["compactions"] == 1
    assert r["moved"] == r["n_bodies"] - 1  # all but the held one
    assert r["after"] == r["before"]
    assert r["held_pos"] == r["body_pos"] and r["held_pos"] != r["held_pos0"]
    if how.get("python_states") and not how.get("load"):
        assert r["same_object"]  # O.bodies[i].state still returns the very Python object held


def test_compaction_changes_no_trajectory(yade_case):
    """The same run with compactStates off moves no State and gives the same bodies, bit for bit."""
    on = yade_case("integrator_cases", "states", python_states=True)
    off = yade_case("integrator_cases", "states", python_states=True, off=True)
    assert off["compactions"] == 0 and off["moved"] == 0 and on["moved"] > 0
    assert float(np.abs(np.array(on["bodies"]) - np.array(off["bodies"])).max()) == 0.0
