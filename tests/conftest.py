from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
GEOMETRIES = ROOT / "geometries"
SHARED_ROBOTS = ROOT.parent / "shared" / "robots"


@pytest.fixture(scope="session")
def geometry_dir() -> Path:
    return GEOMETRIES


@pytest.fixture(scope="session")
def ipanema3():
    import cdprkit

    return cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
