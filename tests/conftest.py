import pytest

from mgtui.devices.sim import SimCell
from mgtui.procedures.settings import GatherSettings
from mgtui.procedures.sim_workflow import sim_gather, sim_manifest
from mgtui.storage.session import Session

SMALL = GatherSettings(cols=6, rows=4, frame_approaches=2)


@pytest.fixture
def small_session(tmp_path):
    """A gathered 6 × 4 session on simulated robot 0."""
    cell = SimCell.create(0)
    session = Session.create(tmp_path / "small", sim_manifest(0, SMALL))
    sim_gather(cell, session)
    yield session, cell
    session.close()


@pytest.fixture(scope="session")
def full_profile(tmp_path_factory):
    """A full 26 × 11 gathering on robot 0, its profile, and the cell it was gathered on."""
    from mgtui.procedures.export import export_profile
    from mgtui.procedures.repeatability import repeatability_pass

    tmp = tmp_path_factory.mktemp("full")
    cell = SimCell.create(0)
    session = Session.create(tmp / "full", sim_manifest(0, GatherSettings()))
    sim_gather(cell, session)
    repeatability_pass(cell.robot, cell.probe, session)
    session.close()
    profile = export_profile(tmp / "full", tmp / "full.toml")
    return tmp / "full", tmp / "full.toml", profile, cell
