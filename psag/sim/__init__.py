"""Differentiable MLS-MPM on warp: materials, colliders, stepping, gradients, observables."""
from . import observables
from .diagnostics import SimulationDiverged, stability_limits
from .materials import MATERIALS, Material, material
from .scene import Collider, ParticleBody, Scene, SimConfig
from .shapes import Shape
from .simulator import Gradients, Rollout, Simulator, StepResult
from .sizing import CFL, WALL_CELLS, padded_box, stable_dt
from .state import ParticleState

__all__ = [
    "MATERIALS", "Collider", "Gradients", "Material", "ParticleBody", "ParticleState", "Rollout", "Scene",
    "Shape", "SimConfig", "SimulationDiverged", "Simulator", "StepResult", "material", "observables",
    "stability_limits", "CFL", "WALL_CELLS", "padded_box", "stable_dt",
]
