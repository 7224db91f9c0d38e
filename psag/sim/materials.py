"""Material records and the presets the five tasks need.

Values are SI. They are the coarse-twin values an explicit MPM at ~1 cm cells can step stably
(real vegetables are far stiffer; the twin keeps their ordering and their yield-to-stiffness
ratio, which is what decides whether a cut or a roll succeeds).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

MODELS = ("elastic", "von_mises", "drucker_prager", "fluid")


@dataclass(frozen=True)
class Material:
    """One material. ``model`` picks the constitutive law:

    - ``elastic``: compressible neo-Hookean (E, nu).
    - ``von_mises``: neo-Hookean with a von Mises return on the Hencky strain (``yield_stress``).
    - ``drucker_prager``: Hencky St. Venant-Kirchhoff with the Drucker-Prager sand return
      (``friction_angle`` in degrees; no tension).
    - ``fluid``: weakly compressible Newtonian fluid; ``E`` is the bulk modulus of its equation of
      state, ``viscosity`` the dynamic viscosity in Pa s; ``nu`` is unused.
    ``friction`` is this material's Coulomb coefficient against colliders; a contact uses the
    geometric mean of it and the collider's.
    """

    name: str
    model: str
    density: float
    E: float
    nu: float = 0.3
    yield_stress: float = math.inf
    friction_angle: float = 0.0
    viscosity: float = 0.0
    friction: float = 0.5

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"material {self.name!r}: unknown model {self.model!r}; expected one of {MODELS}")
        for key in ("density", "E"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"material {self.name!r}: {key} must be a positive finite number, got {value!r}")
        if not (-1.0 < self.nu < 0.5):
            raise ValueError(f"material {self.name!r}: nu must lie in (-1, 0.5), got {self.nu!r}")
        if self.yield_stress <= 0 or math.isnan(self.yield_stress):
            raise ValueError(f"material {self.name!r}: yield_stress must be positive, got {self.yield_stress!r}")
        if not (0.0 <= self.friction_angle < 90.0):
            raise ValueError(f"material {self.name!r}: friction_angle must lie in [0, 90) degrees")
        if self.viscosity < 0 or self.friction < 0:
            raise ValueError(f"material {self.name!r}: viscosity and friction must be non-negative")

    @property
    def mu(self) -> float:
        """Shear modulus (first Lame parameter's partner)."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def lam(self) -> float:
        """First Lame parameter."""
        return self.E * self.nu / ((1.0 + self.nu) * (1.0 - 2.0 * self.nu))

    @property
    def wave_speed(self) -> float:
        """Speed of the fastest (dilatational) wave, which bounds the explicit time step."""
        if self.model == "fluid":
            return math.sqrt(self.E / self.density)
        return math.sqrt((self.lam + 2.0 * self.mu) / self.density)

    @property
    def dp_alpha(self) -> float:
        """Drucker-Prager cone coefficient from the friction angle (Klar et al. 2016)."""
        s = math.sin(math.radians(self.friction_angle))
        return math.sqrt(2.0 / 3.0) * 2.0 * s / (3.0 - s)


def _m(name: str, model: str, **kw) -> Material:
    return Material(name=name, model=model, **kw)


MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        _m("dough", "von_mises", density=1100.0, E=3.0e4, nu=0.3, yield_stress=1.5e3, friction=0.6),
        _m("play_dough", "von_mises", density=1300.0, E=8.0e4, nu=0.3, yield_stress=4.0e3, friction=0.5),
        _m("cucumber", "von_mises", density=950.0, E=3.0e5, nu=0.3, yield_stress=1.5e4, friction=0.4),
        _m("tomato", "von_mises", density=1000.0, E=1.0e5, nu=0.35, yield_stress=5.0e3, friction=0.4),
        _m("banana", "von_mises", density=1050.0, E=5.0e4, nu=0.35, yield_stress=3.0e3, friction=0.4),
        _m("avocado_flesh", "von_mises", density=1050.0, E=4.0e4, nu=0.35, yield_stress=2.0e3, friction=0.4),
        _m("pizza", "von_mises", density=900.0, E=6.0e4, nu=0.3, yield_stress=3.0e3, friction=0.5),
        _m("play_sand", "drucker_prager", density=1600.0, E=1.0e5, nu=0.3, friction_angle=35.0, friction=0.6),
        _m("water", "fluid", density=1000.0, E=2.0e5, viscosity=1.0e-3, friction=0.0),
        _m("cola", "fluid", density=1040.0, E=2.0e5, viscosity=1.5e-3, friction=0.0),
        _m("yogurt", "fluid", density=1050.0, E=2.0e5, viscosity=2.0, friction=0.1),
        _m("jelly", "elastic", density=1000.0, E=2.0e4, nu=0.3, friction=0.5),
    )
}


def material(name: str, **overrides) -> Material:
    """A preset, optionally with some fields replaced (``material("dough", E=5e4)``)."""
    if name not in MATERIALS:
        raise KeyError(f"unknown material preset {name!r}; presets: {sorted(MATERIALS)}")
    unknown = set(overrides) - {f.name for f in dataclasses.fields(Material)}
    if unknown:
        raise KeyError(f"material {name!r}: unknown field(s) {sorted(unknown)}")
    return dataclasses.replace(MATERIALS[name], **overrides)
