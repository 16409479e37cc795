"""Vehicle tests: the solver's disk cache (railcorr.cache) goes to a temporary folder, never the user's home."""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _cache_in_tmp(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("RAILCORR_CACHE_DIR", str(tmp_path_factory.mktemp("railcorr-cache")))
    yield
    mp.undo()
