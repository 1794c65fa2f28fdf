"""The pytest plugin (entry point `pytest11: minimu_ahrs`): a simulated unit per test.

    def test_my_tool(minimu_unit):                       # a running unit, stopped after the test
        conn = mavutil.mavlink_connection(minimu_unit.connection_string)

    @pytest.mark.minimu_unit(board="v5", errors="typical", seed=3, mode="process")
    def test_on_a_v5(minimu_unit): ...

    def test_two_units(minimu_unit_factory):             # start_unit(**options), all stopped after
        a, b = minimu_unit_factory(), minimu_unit_factory(board="v6")

Options are `mavlink.testing.start_unit`'s. Parameters are kept in the test's tmp_path unless
`state_dir` is given. Importing this module imports nothing of the unit: it costs nothing in a
suite that never asks for the fixtures.
"""
from __future__ import annotations

import pytest


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", "minimu_unit(**options): options of the minimu_unit fixture "
                                       "(mavlink.testing.start_unit: mode, board, profile, seed, errors, "
                                       "link, state_dir, params)")


@pytest.fixture
def minimu_unit_factory(tmp_path):
    """`start(**options)` → a running SimulatedUnit; every unit it started is stopped afterwards."""
    from mavlink.testing import start_unit
    units = []

    def start(**options):
        options.setdefault("state_dir", str(tmp_path / f"minimu-ahrs-{len(units)}"))
        unit = start_unit(**options)
        units.append(unit)
        return unit

    try:
        yield start
    finally:
        _stop_all(reversed(units))


def _stop_all(units) -> None:
    """Stop every unit, even when one fails to stop (that error is raised at the end)."""
    failure = None
    for unit in units:
        try:
            unit.stop()
        except Exception as err:  # noqa: BLE001 - the others still get stopped
            failure = failure or err
    if failure is not None:
        raise failure


@pytest.fixture
def minimu_unit(request, minimu_unit_factory):
    """A running simulated unit (options from a `minimu_unit` marker), stopped after the test."""
    marker = request.node.get_closest_marker("minimu_unit")
    return minimu_unit_factory(**(dict(marker.kwargs) if marker else {}))
