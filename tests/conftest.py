"""Fixtures of every test: the solver's disk cache (railcorr.cache) lives in a temporary folder.

Set once for the session, before any test runs, so that in-process studies and the service
processes the tests start (they inherit the environment) never write to the user's home.
"""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _cache_in_tmp(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("RAILCORR_CACHE_DIR", str(tmp_path_factory.mktemp("railcorr-cache")))
    yield
    mp.undo()
