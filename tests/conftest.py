import tomllib
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def published():
    """Published numbers of Bahk & Parker (2013) with their tolerances."""
    return tomllib.loads((DATA / "bahk2013_published.toml").read_text())
