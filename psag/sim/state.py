"""Particle state on a warp device, and its host copy."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp


@dataclass
class ParticleState:
    """Host copy of the particle state (numpy). ``body_id`` indexes the scene's bodies."""

    x: np.ndarray
    v: np.ndarray
    C: np.ndarray
    F: np.ndarray
    body_id: np.ndarray
    material_id: np.ndarray
    body_names: tuple[str, ...]
    material_names: tuple[str, ...] = ()

    def of_material(self, material: str) -> np.ndarray:
        """Boolean mask of the particles of one material."""
        if material not in self.material_names:
            raise KeyError(f"no material named {material!r}; materials: {list(self.material_names)}")
        return self.material_id == self.material_names.index(material)

    def of(self, body: str) -> np.ndarray:
        """Boolean mask of the particles of one body."""
        if body not in self.body_names:
            raise KeyError(f"no body named {body!r}; bodies: {list(self.body_names)}")
        return self.body_id == self.body_names.index(body)


class DeviceState:
    """x, v, C, F of every particle on one device."""

    FIELDS = ("x", "v", "C", "F")

    def __init__(self, n: int, device, requires_grad: bool = False):
        self.x = wp.zeros(n, dtype=wp.vec3, device=device, requires_grad=requires_grad)
        self.v = wp.zeros(n, dtype=wp.vec3, device=device, requires_grad=requires_grad)
        self.C = wp.zeros(n, dtype=wp.mat33, device=device, requires_grad=requires_grad)
        self.F = wp.zeros(n, dtype=wp.mat33, device=device, requires_grad=requires_grad)

        # positions and velocities between the collider push-out passes of a substep
        self.stages = []
        self._requires_grad = requires_grad
        self._device = device

    def stage(self, k: int):
        """The k-th intermediate (x, v) pair, allocated on first use."""
        while len(self.stages) <= k:
            n = self.x.shape[0]
            self.stages.append((wp.zeros(n, dtype=wp.vec3, device=self._device, requires_grad=self._requires_grad),
                                wp.zeros(n, dtype=wp.vec3, device=self._device, requires_grad=self._requires_grad)))
        return self.stages[k]

    def arrays(self):
        return [getattr(self, f) for f in self.FIELDS]

    def assign(self, other: "DeviceState") -> None:
        for a, b in zip(self.arrays(), other.arrays()):
            wp.copy(a, b)

    def load(self, host: dict[str, np.ndarray]) -> None:
        for f in self.FIELDS:
            getattr(self, f).assign(host[f])

    def _host(self, a) -> np.ndarray:
        # a CPU array's numpy() is a view of it, a CUDA one's a fresh host copy (copied once more,
        # that was 5-10 ms per checkpoint at 128^3)
        h = a.numpy()
        return h.copy() if wp.get_device(self._device).is_cpu else h

    def to_host(self) -> dict[str, np.ndarray]:
        return {f: self._host(getattr(self, f)) for f in self.FIELDS}

    def zero_grad(self) -> None:
        for a in self.arrays() + [b for pair in self.stages for b in pair]:
            if a.grad is not None:
                a.grad.zero_()

    def grads_to_host(self) -> dict[str, np.ndarray]:
        return {f: self._host(getattr(self, f).grad) for f in self.FIELDS}

    def copy_grads_from(self, other: "DeviceState") -> None:
        """These fields' adjoints := other's, on the device (the backward's carry between segments)."""
        for f in self.FIELDS:
            wp.copy(getattr(self, f).grad, getattr(other, f).grad)

    def add_grads(self, grads: dict[str, np.ndarray]) -> None:
        for f, g in grads.items():
            if f not in self.FIELDS:
                raise KeyError(f"no state field {f!r} to take a gradient of; fields: {self.FIELDS}")
            arr = getattr(self, f)
            arr.grad.assign(arr.grad.numpy() + np.asarray(g, np.float32).reshape(arr.grad.numpy().shape))
