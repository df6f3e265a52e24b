"""Shared fixtures and the ``--runslow`` option.

Slow tests (marked ``@pytest.mark.slow``, more than a few seconds each) are skipped unless
pytest is given ``--runslow``. Closed-loop runs are cached for the whole session, because
several test modules read the same 60 s traces.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import pytest

from agents.controllers import closed_loop
from agents.metrics import trace_metrics
from uavbuoy_gym.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_DIR = ROOT / "configs" / "scenarios"
CASE_FILES = {"C1": SCENARIO_DIR / "icra2021_c1.yaml", "C2": SCENARIO_DIR / "icra2021_c2.yaml"}


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", default=False, help="run slow tests")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow"):
        return
    skip_slow = pytest.mark.skip(reason="slow test: give --runslow to run it")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip_slow)


@functools.cache
def scenario(case: str, profile: str = "icra2021") -> Scenario:
    """Case ``C1``/``C2`` of the paper under a physics profile; ``"default-rigid"`` is the
    default profile with the rigid cable."""
    name, _, cable = profile.partition("-")
    sc = load_scenario(CASE_FILES[case])
    sc = sc if sc.profile == name else sc.with_profile(name)
    if cable:
        sc = dataclasses.replace(sc, plant=sc.plant.with_options(cable=cable))
    return sc


@functools.cache
def _run(case: str, profile: str, controller: str):
    sc = scenario(case, profile)
    tr = closed_loop(sc, controller)
    return tr, trace_metrics(tr.columns, sc.plant)


@pytest.fixture(scope="session")
def run_case():
    """``run_case(case, profile, controller) -> (trace, metrics)``, cached per session.

    The traces are shared: tests must not modify their arrays.
    """
    return _run


@pytest.fixture(scope="session")
def get_scenario():
    """``get_scenario(case, profile="icra2021") -> Scenario``."""
    return scenario
