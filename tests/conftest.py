"""Shared fixtures: synthetic demonstrations generated in code (no data downloads)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

# Property tests (hypothesis). The default profile "ci" -- used by CI *and* by the README's
# plain ``python -m pytest`` -- runs a fixed set of examples per test (derandomised), so a
# user's run checks exactly what CI checked. CI then runs a bounded random batch
# (``.ci/run``: ``pytest -m property --hypothesis-profile=random --hypothesis-seed=SEED``)
# and prints the seed, so a property that claims more than holds is caught and replayable.
# Pick another profile with MOTORBASE_HYPOTHESIS_PROFILE or --hypothesis-profile.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("random", derandomize=False, deadline=None, print_blob=True,
                          database=None)
settings.load_profile(os.environ.get("MOTORBASE_HYPOTHESIS_PROFILE", "ci"))


def pytest_configure(config):
    config.addinivalue_line("markers", "property: a hypothesis property test (marked "
                                       "automatically; select with -m property)")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if getattr(getattr(item, "obj", None), "is_hypothesis_test", False):
            item.add_marker(pytest.mark.property)


def pytest_report_header(config):
    seed = config.getoption("hypothesis_seed", default=None)
    return (f"hypothesis profile: {settings.get_current_profile_name()}"
            + (f"; seed {seed} (rerun: python -m pytest -m property "
               f"--hypothesis-profile=random --hypothesis-seed={seed})" if seed else ""))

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
