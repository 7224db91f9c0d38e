"""ShapesConfig: the `shapes` section of params.yaml (the helper stage of graph) after the profile.

The procedural shape library (how many instances per category, their seeds, how far they must stay
from every object of the scene specs) and the PointNet++-style encoder trained on partial, noisy
views of it.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass

from psag.config import output_path


@dataclass(frozen=True)
class LibraryConfig:
    per_category: int = 16        # procedural instances of every category
    seed: int = 7919              # library seeds start here; a draw copying a scene spec's object is skipped
    surface_points: int = 1024    # points sampled on every library mesh
    min_corpus_chamfer_m: float = 0.001   # closer to a scene object than this (or 1.25 sampling floors): a near-copy

    def __post_init__(self) -> None:
        if self.per_category < 1 or self.surface_points < 64:
            raise ValueError("library.per_category must be >= 1 and library.surface_points >= 64")


@dataclass(frozen=True)
class EncoderConfig:
    points: int = 128             # points per (partial) training cloud
    embed_dim: int = 64
    epochs: int = 30
    views_per_shape: int = 8      # partial, noisy views of every library shape per epoch
    batch: int = 64
    lr: float = 2.0e-3
    noise_m: float = 0.002        # Gaussian noise on training points
    depth_noise_m: float = 0.0    # perceived-depth noise along the viewing rays: std up to this per view
    outlier_fraction: float = 0.0 # share of training points thrown 3x depth_noise_m along their ray
    seed: int = 0
    threads: int = 1              # torch threads (the machine is shared; one is faster under load)

    def __post_init__(self) -> None:
        if self.points < 32 or self.embed_dim < 4 or self.epochs < 1 or self.views_per_shape < 1:
            raise ValueError("encoder.points >= 32, embed_dim >= 4, epochs >= 1, views_per_shape >= 1")
        if not (self.depth_noise_m >= 0 and 0 <= self.outlier_fraction < 1):
            raise ValueError(f"encoder.depth_noise_m must be >= 0 and outlier_fraction in [0, 1), got "
                             f"{self.depth_noise_m}, {self.outlier_fraction}")


@dataclass(frozen=True)
class ShapesConfig:
    dir: str = output_path("data/shapes/default")   # the stage's output folder (one per profile), read by graph
    library: LibraryConfig = LibraryConfig()
    encoder: EncoderConfig = EncoderConfig()


def library_dir(ws) -> pathlib.Path:
    """The shapes stage's output of ws's profile (shapes.dir): the library the later stages retrieve from."""
    return ws.root / ws.config("shapes", ShapesConfig).dir
