"""Shared fixtures: runs that several tests read are made once per session."""

import pytest

from diffdrive import Params
from diffdrive.scenarios import get


@pytest.fixture(scope="session")
def paper():
    return Params()


@pytest.fixture(scope="session")
def s_curve_reference(paper):
    from analytic.reference import simulate

    return simulate(paper, get("s-curve"))
