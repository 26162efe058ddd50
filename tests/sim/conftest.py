import pytest

from clap_core.errors import UsageError
from clap_core.sim.world import check_renderer


@pytest.fixture
def egl():
    """Skips the test where PyBullet's EGL plugin does not load."""
    try:
        check_renderer("egl")
    except UsageError:
        pytest.skip("PyBullet's EGL plugin does not load here")
