"""PSAG: one-shot imitation from a single demonstration video."""
__version__ = "0.1.0"
