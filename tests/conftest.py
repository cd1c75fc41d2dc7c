import pytest
from hypothesis import settings

# Property tests: fixed examples (the same run in CI as here), no wall-clock deadline
# (first calls import scipy and compile models).
settings.register_profile("ahbm", deadline=None, derandomize=True, max_examples=60)
settings.load_profile("ahbm")

from ahbm import scenarios
from ahbm.config import load
from ahbm.run import run


@pytest.fixture(scope="session")
def armanda_runs(tmp_path_factory):
    """Full 2 s ARMANDA runs (no plots), shared by the tests that read their files."""
    base = tmp_path_factory.mktemp("armanda")
    cache = {}

    def get(label, *sets, passive=False):
        key = (label, sets, passive)
        if key not in cache:
            cfg = load("armanda", sets=list(sets))
            cache[key] = run(scenarios.get("armanda"), cfg, base / label, passive=passive, plots=False)
        return cache[key]
    return get
