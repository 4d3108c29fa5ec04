"""Shared fixtures: synthetic demonstrations generated in code (no data downloads)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

# CI runs the property tests on a fixed set of examples (reproducible runs); locally they
# explore new random examples every time.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

from motorbase import Trajectory


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on s in [0, 1]."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def make_demo(n_dims: int = 3, n_steps: int = 1001, duration: float = 1.0, seed: int = 0,
              wiggle: float = 0.2) -> Trajectory:
    """Minimum-jerk reach plus a Hann-windowed sinusoid per dimension."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n_steps)
    s = t / duration
    y0 = rng.uniform(-1, 1, n_dims)
    g = y0 + rng.choice([-1, 1], n_dims) * rng.uniform(0.5, 1.5, n_dims)
    freq = rng.uniform(1, 3, n_dims)
    amp = wiggle * rng.uniform(0.5, 1.0, n_dims)
    y = y0 + (g - y0) * min_jerk(s)[:, None] + amp * np.sin(2 * np.pi * freq * s[:, None]) * np.hanning(n_steps)[:, None]
    return Trajectory(t, y, meta={"name": "synthetic"})


@pytest.fixture
def demo3() -> Trajectory:
    return make_demo()


@pytest.fixture
def minjerk1() -> Trajectory:
    t = np.linspace(0.0, 1.0, 1001)
    return Trajectory(t, min_jerk(t)[:, None])
