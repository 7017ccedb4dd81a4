"""YADE materials and contact functors of the cohesive Hertz-Mindlin law.

Use inside ``yade``::

    from drummix import materials
    mat = materials.paper_material()            # Table 1, high cohesion, one line
    O.materials.append(mat)
    O.engines = [..., materials.interaction_loop(), ...]
"""
from __future__ import annotations

import math
from typing import Any

from .presets import ParticleMaterial, check_range


def yade_material(p: ParticleMaterial, label: str = "") -> Any:
    """A ``CohHertzMindlinMat`` from a :class:`ParticleMaterial` (converts G to E, mu_s to an angle)."""
    import yade  # noqa: F401  (the class is a YADE builtin once yade is imported)
    from yade.wrapper import CohHertzMindlinMat

    p.validate()
    return CohHertzMindlinMat(
        young=p.young, poisson=p.poisson, density=p.density,
        frictionAngle=math.atan(p.static_friction), restitution=p.restitution,
        rollingFriction=p.rolling_friction, cohesionEnergyDensity=p.cohesion, label=label)


def paper_material(cohesion: float = 4500.0, label: str = "particles") -> Any:
    """Table 1 of the paper as a ``CohHertzMindlinMat`` with cohesion k [J/m^3] (default: high)."""
    return yade_material(ParticleMaterial(cohesion=cohesion), label)


def critical_time_step(p: ParticleMaterial, radius: float, fraction: float = 0.2) -> float:
    """``fraction`` of the Rayleigh time of a sphere of ``radius`` [m] [s]."""
    check_range("radius", radius, radius > 0, "> 0 m")
    check_range("fraction", fraction, 0 < fraction <= 1, "0 < fraction <= 1")
    return fraction * p.rayleigh_time(radius)


def interaction_loop(area_law: str = "EdemV1", verlet: bool = True, **law_options: Any) -> Any:
    """The interaction loop for spheres, facets and walls with the cohesive Hertz-Mindlin law:
    ``VerletInteractionLoop`` (same contacts and forces, far fewer visits of potential contacts)
    or, with ``verlet=False``, YADE's plain ``InteractionLoop``."""
    from yade.wrapper import (Ig2_Facet_Sphere_ScGeom, Ig2_Sphere_Sphere_ScGeom, Ig2_Wall_Sphere_ScGeom,
                              Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys,
                              InteractionLoop, Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin, VerletInteractionLoop)

    return (VerletInteractionLoop if verlet else InteractionLoop)(
        [Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
        [Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys()],
        [Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin(areaLaw=area_law, **law_options)])


def yade_mindlin_functors(restitution: float) -> tuple[list, list]:
    """YADE's own Hertz-Mindlin (``Ip2_FrictMat_FrictMat_MindlinPhys`` + ``Law2_ScGeom_MindlinPhys_Mindlin``,
    no cohesion) with EDEM's damping for ``restitution``: the baseline the benchmarks compare with.
    YADE's betan/betas multiply 2 sqrt(k m); EDEM's coefficient is 2 sqrt(5/6) |beta| sqrt(k m)."""
    from yade.wrapper import Ip2_FrictMat_FrictMat_MindlinPhys, Law2_ScGeom_MindlinPhys_Mindlin
    ln_e = math.log(restitution)
    beta = math.sqrt(5 / 6) * abs(ln_e / math.sqrt(ln_e**2 + math.pi**2))
    return [Ip2_FrictMat_FrictMat_MindlinPhys(betan=beta, betas=beta)], [Law2_ScGeom_MindlinPhys_Mindlin()]
