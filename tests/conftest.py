"""Shared fixtures: synthetic demonstrations generated in code (no data downloads)."""

from __future__ import annotations

import itertools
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


# ------------------------------------------------------------- external services
# Tests that need a server (PostgreSQL here; DDS for others) carry ``@pytest.mark.service``.
# Locally they skip, with the reason, when the service cannot be started. In CI (the
# environment variable CI is set) such a skip is turned into a failure, so a CI run that
# silently lost its PostgreSQL (or DDS) tests cannot pass.
def pytest_configure(config):
    config.addinivalue_line(
        "markers", "service: needs an external service (e.g. a local PostgreSQL server); "
        "skipped locally when it is unavailable, a failure in CI")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get("CI") and item.get_closest_marker("service"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = (f"service test skipped in CI (CI={os.environ['CI']!r}): {reason}; "
                           "CI must provide the service")


@pytest.fixture(scope="session")
def postgres_server():
    """A throw-away PostgreSQL server (initdb + pg_ctl on 127.0.0.1, as user postgres)."""
    import shutil
    import tempfile

    from motorbase.database.pgserver import LocalPostgres, find_postgres_bin
    from motorbase.errors import ServiceError

    pytest.importorskip("psycopg", reason="psycopg (extra motorbase[fleet]) is not installed")
    if find_postgres_bin() is None:
        pytest.skip("PostgreSQL server binaries (initdb, pg_ctl) not found on PATH or in "
                    "/usr/lib/postgresql/*/bin; install with 'apt-get install -y postgresql'")
    folder = tempfile.mkdtemp(prefix="motorbase-pg-")
    server = LocalPostgres(folder, durable=False)
    try:
        server.start()
    except ServiceError as exc:
        shutil.rmtree(folder, ignore_errors=True)
        pytest.skip(f"could not start a local PostgreSQL server: {exc}")
    yield server
    server.stop()
    shutil.rmtree(folder, ignore_errors=True)


_DATABASES = itertools.count()


@pytest.fixture
def postgres_url(postgres_server):
    """URL of a fresh, empty database on the session's PostgreSQL server."""
    return postgres_server.create_database(f"test_{os.getpid()}_{next(_DATABASES)}")


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.service)])
def store_url(request, tmp_path) -> str:
    """A location for a new motion store, once per backend: an SQLite file, a PostgreSQL URL."""
    if request.param == "sqlite":
        return str(tmp_path / "motion.db")
    return request.getfixturevalue("postgres_url")
