import os
import warnings

import pytest
from hypothesis import HealthCheck, settings

# The fuzz tests' profile in the suite: derandomised (every run draws the same cases, so a failure
# reproduces), no deadline (a shared machine's timings vary), no example database; each test sets
# its max_examples. HYPOTHESIS_PROFILE=explore draws new random cases instead.
settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)
settings.register_profile("explore", parent=settings.get_profile("ci"), derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "slow: training, process pools and Ray, subprocesses, soak and speed runs, and the revalidation of the "
        "shipped models (deselect with -m 'not slow' for the fast tier; CI runs everything)",
    )


@pytest.fixture
def no_warnings():
    """Turn every warning inside the test into an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield
