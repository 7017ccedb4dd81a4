"""Scenes saved by an earlier build still load: users' saved scenes and a campaign's checkpoints
must survive a plugin update (a saved attribute added to a class changes the file format;
docs/fast-path.md, "Saved attributes are part of the file format")."""
from __future__ import annotations

from conftest import REPO

SAVED = REPO / "tests" / "python" / "data" / "drum_saved_2de6ac9.yade.bz2"


def test_a_drum_saved_by_an_earlier_build_loads_and_runs(yade_case):
    """The tiny periodic drum saved at 2de6ac9 (made by cases/saved_cases.py make, 300 steps into
    its rotation: 110 real contacts) loads with every drummix class it holds, keeps its contacts
    and runs 50 more steps with finite positions. A class whose saved attributes changed since
    makes O.load fail here. (If a change must break old saves, say so and save this file anew.)"""
    r = yade_case("saved_cases", "load", path=str(SAVED), steps=50)
    assert {"DrumRotationEngine", "GridCollider", "LeanNewtonIntegrator", "VerletInteractionLoop"} <= set(r["engines"]), r
    assert r["phys"] == ["CohHertzMindlinPhys"] and r["real_at_load"] == 110, r
    assert r["steps"] == 50 and r["real"] > 50 and r["finite"], r
