"""The plugin's folders are layers (docs/fast-path.md, "Layers"): each may include only the
layers below it, the fast path fuses laws through physics/FusedLaw.hpp alone, and the engines
the fast path knows by class are listed in one place (fastpath/KnownEngines.cpp)."""
from __future__ import annotations

import re
from pathlib import Path

PLUGINS = Path(__file__).resolve().parents[2] / "yade_plugins"
# layer -> the layers it may include (besides itself)
ALLOWED = {"common": set(), "physics": {"common"}, "drum": {"common"}, "fastpath": {"common", "physics", "drum"}}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')  # C string literals (docstrings may name classes)


def code(p: Path) -> str:
    """The source without its include lines' targets and string literals."""
    return STRING.sub('""', p.read_text())


def sources():
    return sorted(p for p in PLUGINS.rglob("*") if p.suffix in (".hpp", ".cpp"))


def test_every_source_is_in_a_layer_and_includes_only_layers_below():
    assert sources(), "no plugin sources found"
    bad = []
    for p in sources():
        layer = p.relative_to(PLUGINS).parts[0]
        assert layer in ALLOWED, f"{p.relative_to(PLUGINS)} is outside the layers {sorted(ALLOWED)}"
        for inc in INCLUDE.findall(p.read_text()):
            target = inc.split("/")[0]
            assert target in ALLOWED, f"{p.relative_to(PLUGINS)} includes {inc!r}: not a path from yade_plugins/"
            if target != layer and target not in ALLOWED[layer]:
                bad.append(f"{p.relative_to(PLUGINS)} includes {inc}")
    assert not bad, "layering broken: " + "; ".join(bad)


def test_the_loop_knows_no_law_by_name():
    """VerletInteractionLoop fuses any FusedLaw: neither it nor the integrator names our law."""
    for name in ("VerletInteractionLoop.hpp", "VerletInteractionLoop.cpp", "LeanNewtonIntegrator.hpp", "LeanNewtonIntegrator.cpp"):
        text = code(PLUGINS / "fastpath" / name)
        assert "CohHertzMindlin" not in text, name
    assert "class FusedLaw" in (PLUGINS / "physics" / "FusedLaw.hpp").read_text()
    assert "public FusedLaw" in (PLUGINS / "physics" / "CohHertzMindlin.hpp").read_text()


def test_engines_are_known_by_class_in_one_place():
    """Exact-class tests of an engine (typeid, or the loop's exactly<>) appear only in
    fastpath/KnownEngines.cpp."""
    engines = ("ForceResetter", "InsertionSortCollider", "GridCollider", "DrumRotationEngine", "BoundedRollingFriction",
               "NewtonIntegrator", "LeanNewtonIntegrator", "InteractionLoop", "VerletInteractionLoop")
    pattern = re.compile(r"(typeid\(|exactly<(const )?)(%s)\b" % "|".join(engines))
    found = {p.relative_to(PLUGINS).as_posix() for p in sources() if pattern.search(code(p))}
    assert found == {"fastpath/KnownEngines.cpp"}, found
