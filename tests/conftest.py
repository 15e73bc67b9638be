"""Shared fixtures: robots are loaded once per test session."""

from __future__ import annotations

import pytest

import deltatol


@pytest.fixture(scope="session")
def delta_revolute() -> deltatol.Robot:
    return deltatol.load("delta_revolute")


@pytest.fixture(scope="session")
def delta_prismatic() -> deltatol.Robot:
    return deltatol.load("delta_prismatic")
