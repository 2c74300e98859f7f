"""Shared fixtures, the training tests' (tests/training/conftest.py): one torch thread, and a tiny
simulated-world folder of synthetic "hair" blobs for the outline refiner's training."""

from tests.training.conftest import one_torch_thread, write_sim  # noqa: F401 (fixtures)
