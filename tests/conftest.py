import os

import numpy as np
import pytest

# the shared checks' asserts say what failed, as the tests' own do
pytest.register_assert_rewrite("tests.solver.funicular.checks")

# Keep tests away from the user's real settings.
os.environ.setdefault("PLANARLINES_CONFIG_DIR", "")
# Mesa's llvmpipe (the software OpenGL of the test machines) rasterises in the rendering thread:
# its worker threads once deadlocked in a translucent render (pthread_cond_wait under
# vtkOrderIndependentTranslucentPass, the test run hung for good); read before any GL context.
os.environ.setdefault("LP_NUM_THREADS", "0")


@pytest.fixture(autouse=True)
def _isolated_settings(tmp_path, monkeypatch):
    cfg = tmp_path / "config"
    cfg.mkdir()
    monkeypatch.setenv("PLANARLINES_CONFIG_DIR", str(cfg))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(cfg))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (tmp_path / "home").mkdir()
    yield


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
