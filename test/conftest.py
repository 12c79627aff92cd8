"""Shared fixtures: the shipped paper vehicle."""

import pytest

from quad_emergency.core.vehicle import load_vehicle


@pytest.fixture(scope='session')
def vehicle():
    """Return the paper's example vehicle (config/vehicle.yaml)."""
    return load_vehicle()
