"""Parameter presets. The paper preset is Table 1 of the paper (docs/paper.md)."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any


class ParameterError(ValueError):
    """A parameter is outside its allowed range; the message names it."""


def check_range(name: str, value: float, ok: bool, allowed: str) -> None:
    """Raise ParameterError naming ``name``, its value and the allowed range unless ``ok``."""
    if not ok or (isinstance(value, float) and math.isnan(value)):
        raise ParameterError(f"{name}={value!r} is out of range (allowed: {allowed})")


ROLLING_MODELS = ("standard", "relative")


@dataclass(frozen=True)
class ParticleMaterial:
    """One material of the cohesive Hertz-Mindlin law, in SI units."""

    shear_modulus: float = 1e5  # G [Pa]
    poisson: float = 0.25  # nu [-]
    density: float = 90.0  # rho [kg/m^3]
    restitution: float = 0.5  # e [-]
    static_friction: float = 0.5  # mu_s [-]
    rolling_friction: float = 0.01  # mu_r [-]
    cohesion: float = 4500.0  # k [J/m^3]

    @property
    def young(self) -> float:
        """Young modulus E = 2 G (1 + nu) [Pa]."""
        return 2.0 * self.shear_modulus * (1.0 + self.poisson)

    def validate(self, prefix: str = "") -> None:
        check_range(prefix + "shear_modulus", self.shear_modulus, self.shear_modulus > 0, "> 0 Pa")
        check_range(prefix + "poisson", self.poisson, -1 < self.poisson < 0.5, "-1 < poisson < 0.5")
        check_range(prefix + "density", self.density, self.density > 0, "> 0 kg/m^3")
        check_range(prefix + "restitution", self.restitution, 0 < self.restitution <= 1, "0 < e <= 1")
        check_range(prefix + "static_friction", self.static_friction, self.static_friction >= 0, ">= 0")
        check_range(prefix + "rolling_friction", self.rolling_friction, self.rolling_friction >= 0, ">= 0")
        check_range(prefix + "cohesion", self.cohesion, self.cohesion >= 0, ">= 0 J/m^3")

    def rayleigh_time(self, radius: float) -> float:
        """Rayleigh time pi R sqrt(rho/G) / (0.1631 nu + 0.8766) [s]."""
        return math.pi * radius * math.sqrt(self.density / self.shear_modulus) / (0.1631 * self.poisson + 0.8766)


@dataclass(frozen=True)
class DrumPreset:
    """A drum scene. Defaults: Table 1 of the paper, high cohesion, 4 baffles of L_b/R = 0.5."""

    drum_radius: float = 0.200  # R [m]
    drum_length: float = 0.060  # L [m] (axial, periodic)
    particle_diameter: float = 0.007  # d_p [m]
    n_particles: int = 5500
    rpm: float = 10.0  # [rev/min]
    ramp_time: float = 0.0  # linear speed ramp at the start of rotation [s]
    baffle_count: int = 4
    baffle_ratio: float = 0.5  # L_b / R [-]
    particle: ParticleMaterial = field(default_factory=ParticleMaterial)
    wall: ParticleMaterial | None = None  # particle-wall values; None: the particle values
    periodic: bool = True
    dt_fraction: float = 0.2  # time step as a fraction of the Rayleigh time [-]
    seed: int = 1
    rolling_model: str = "standard"  # "standard" (EDEM's, the paper's) or "relative" (as LIGGGHTS cdt)

    def with_overrides(self, **kw: Any) -> "DrumPreset":
        return replace(self, **kw)

    @property
    def wall_material(self) -> ParticleMaterial:
        return self.wall if self.wall is not None else self.particle

    def validate(self) -> None:
        check_range("drum_radius", self.drum_radius, self.drum_radius > 0, "> 0 m")
        check_range("drum_length", self.drum_length, self.drum_length > 0, "> 0 m")
        check_range("particle_diameter", self.particle_diameter,
                    0 < self.particle_diameter < self.drum_radius, "0 < d_p < drum_radius")
        check_range("n_particles", self.n_particles, self.n_particles >= 1, ">= 1")
        check_range("rpm", self.rpm, self.rpm > 0, "> 0 rev/min")
        check_range("ramp_time", self.ramp_time, self.ramp_time >= 0, ">= 0 s")
        check_range("baffle_count", self.baffle_count, self.baffle_count >= 0, ">= 0")
        check_range("baffle_ratio", self.baffle_ratio, 0 <= self.baffle_ratio < 1, "0 <= L_b/R < 1")
        check_range("dt_fraction", self.dt_fraction, 0 < self.dt_fraction <= 0.3,
                    "0 < dt_fraction <= 0.3 of the Rayleigh time (EDEM practice: 0.1-0.3)")
        check_range("rolling_model", self.rolling_model, self.rolling_model in ROLLING_MODELS,
                    " or ".join(repr(m) for m in ROLLING_MODELS))
        self.particle.validate("particle.")
        self.wall_material.validate("wall.")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


PAPER_LOW_COHESION = 1500.0  # J/m^3
PAPER_HIGH_COHESION = 4500.0  # J/m^3


def paper_preset(cohesion: float = PAPER_HIGH_COHESION, **overrides: Any) -> DrumPreset:
    """Table 1 of the paper with the given cohesion energy density [J/m^3]."""
    return DrumPreset(particle=ParticleMaterial(cohesion=cohesion)).with_overrides(**overrides)
