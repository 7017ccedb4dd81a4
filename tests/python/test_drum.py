"""Rotating facet drum and scene assembly in YADE: kinematics, short runs in both boundary
modes, the bed's angle of repose and baffle lifting, and parameter guards."""
from __future__ import annotations

import math

import pytest


def test_drum_kinematics_and_revolution(yade_case):
    """Every facet point moves at omega x r (to rounding: 1e-12 m/s against speeds of 0.2 m/s),
    and after one revolution, ramp included, the mesh is back where it started (1e-12 m:
    the angle is integrated analytically, no drift)."""
    r = yade_case("drum_cases", "kinematics", rpm=10.0, ramp=0.5, dt=1e-3)
    assert r["max_speed"] == pytest.approx(2 * math.pi / 6 * 0.2, rel=1e-6)
    assert r["worst_velocity_error"] < 1e-12
    assert r["pose_error"] < 1e-12
    assert r["revolutions"] == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("periodic", [True, False])
def test_short_run_keeps_every_particle(yade_case, periodic):
    """A tiny drum (R = 50 mm, 120 particles, 20 rpm) turned for 1.5 s: no particle leaves,
    in the axially periodic cell (shell in three rings of L/3) and with end walls, where every
    particle also stays inside [0, L]."""
    r = yade_case("drum_cases", "short_run", n=120, periodic=periodic, duration=1.5)
    assert r["n"] == 120
    assert r["escaped"] == 0
    # the recorder's state: bit for bit the bodies' positions and velocities, and escaped()
    # counts from the state it is given (one particle put outside: 1) instead of reading again
    assert r["state_exact"]
    assert r["escaped_now"] == 0 and r["escaped_given"] == 1
    assert r["revolutions"] == pytest.approx(r["time"] * 20 / 60, rel=1e-9)
    assert r["time"] == pytest.approx(1.5, abs=0.01)
    assert r["interactions"] > 120  # a settled, touching bed
    if not periodic:
        assert 0 < r["y_min"] and r["y_max"] < 0.03


def test_angle_of_repose_without_baffles_or_cohesion(yade_case):
    """The dynamic angle of repose of non-cohesive spheres (mu_s = 0.5) in the rolling regime
    (Fr = w^2 R/g = 0.02) is a granular one, and it rises with rolling resistance, which is
    what holds a pile of spheres up. Plausible range for mu_r = 0.01: 12-30 deg (a flowing
    frictional bed needs more than ~10 deg; smooth spheres with almost no rolling resistance
    do not stand steeper than ~30 deg); mu_r = 0.1 must be steeper by more than 2 deg (the
    sample-to-sample spread of the median over 1.5 s is ~1 deg)."""
    kw = dict(n=250, radius=0.07, periodic=True, rpm=15.0, duration=2.5, settle_window=1.0)
    low = yade_case("drum_cases", "short_run", mu_r=0.01, **kw)
    high = yade_case("drum_cases", "short_run", mu_r=0.1, **kw)
    assert low["escaped"] == 0 and high["escaped"] == 0
    assert 12.0 <= low["angle"] <= 30.0, low["angles"]
    assert high["angle"] > low["angle"] + 2.0, (low["angle"], high["angle"])


def test_baffles_lift_particles_above_the_axis(yade_case):
    """With four baffles of L_b/R = 0.5 particles ride a quarter radius above the axis level
    inside the baffles' sweep during half a revolution; a bed of the same size without baffles
    never reaches there (fill ~25 %, surface angle < 30 deg)."""
    with_b = yade_case("drum_cases", "short_run", n=120, baffles=4, ratio=0.5, rpm=20.0, duration=1.6)
    without = yade_case("drum_cases", "short_run", n=120, baffles=0, ratio=0.0, rpm=20.0, duration=1.6)
    assert with_b["escaped"] == 0
    # before rotation the bed lies at the bottom (nothing rests on a baffle): its highest
    # particle is within three diameters of a flat bed's top at solid fraction 0.6
    assert with_b["z_top0"] < with_b["z_bed"] + 3 * 0.007
    assert with_b["lifted"] >= 3
    assert without["lifted"] == 0


@pytest.mark.parametrize("overrides,name", [
    (dict(baffle_ratio=1.0, baffle_count=4), "baffle_ratio"),
    (dict(baffle_count=-1), "baffle_count"),
    (dict(rpm=0.0), "rpm"),
    (dict(n_particles=5000), "n_particles"),
    (dict(dt_fraction=0.5), "dt_fraction"),
])
def test_bad_scene_parameters_are_refused_before_running(yade_case, overrides, name):
    r = yade_case("drum_cases", "validate", preset=overrides)
    assert r["error"] is not None and name in r["error"], r


def test_time_step_above_the_stable_limit_is_refused(yade_case):
    r = yade_case("drum_cases", "validate", preset={}, dt=1e-3)
    assert r["error"] is not None and "dt=" in r["error"] and "Rayleigh" in r["error"]


def test_short_periodic_drum_with_long_baffles_gets_its_particles(yade_case):
    """Half the paper's length with L_b/R = 0.75: the default cloud (up to 0.6 R above the axis,
    margins at the period's ends) holds too few centres clear of the baffles, the fallback
    (taller, periodic along the axis) holds them all. No two spheres may overlap (beyond 1 nm,
    rounding of the cloud's own spacing), across the period included; an impossible count is
    still refused, naming it."""
    r = yade_case("drum_cases", "cloud", cohesion=1500.0,
                  overrides=dict(drum_length=0.03, n_particles=2750, baffle_ratio=0.75))
    assert r["error"] is None and r["particles"] == 2750 and r["overlaps"] == 0, r
    r = yade_case("drum_cases", "cloud", cohesion=1500.0,
                  overrides=dict(drum_length=0.03, n_particles=5000, baffle_ratio=0.75))
    assert r["error"] and "n_particles=5000" in r["error"], r


def test_run_steps_returns_when_the_steps_are_done(yade_case):
    """O.run(n, True) waits in YADE's 40 ms sleeps: 20 one-step calls take >= 20 x ~40 ms
    (measured here: the step itself is microseconds). run_steps polls every millisecond, so the
    same 20 calls take well under 20 x 40 ms; the bound (0.3 s, 15 ms a call) leaves room for a
    loaded machine and fails for the old wait. Both make exactly the steps asked for."""
    r = yade_case("drum_cases", "run_steps", calls=20)
    assert r["run_steps"]["iterations"] == 20 and r["o_run_wait"]["iterations"] == 20
    assert r["o_run_wait"]["wall"] > 0.5, r  # the contrast: the bound below can tell the two apart
    assert r["run_steps"]["wall"] < 0.3, r
    assert "steps = 0" in r["zero"] and ">= 1" in r["zero"]
    # an engine raising in the simulation thread: reported with the iteration reached (YADE's
    # O.wait() would return silently once the thread has stopped)
    assert r["failed"] is not None and "step(s) short of" in r["failed"], r
