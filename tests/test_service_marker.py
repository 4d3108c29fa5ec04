"""The ``service`` marker: a skipped service test is a skip locally and a failure in CI."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

SKIPPING = '''
import pytest

@pytest.mark.service
def test_needs_a_server():
    pytest.skip("no server here")

def test_plain_skip_stays_a_skip():
    pytest.skip("not a service test")
'''


def run(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess:
    shutil.copy(Path(__file__).with_name("conftest.py"), tmp_path / "conftest.py")
    (tmp_path / "test_x.py").write_text(SKIPPING)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rfs", "-p", "no:cacheprovider",
                           str(tmp_path)], cwd=tmp_path, env=env, capture_output=True,
                          text=True, check=False)


def test_service_skip_fails_in_ci_only(tmp_path):
    local = run(tmp_path, None)
    assert local.returncode == 0 and "2 skipped" in local.stdout, local.stdout
    ci = run(tmp_path, "true")
    assert ci.returncode == 1 and "1 failed, 1 skipped" in ci.stdout, ci.stdout
    assert "service test skipped in CI" in ci.stdout and "no server here" in ci.stdout
