"""Shared helpers for the test-suite (the reference itself lives in oracle.py)."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile(
    "dampedra",
    deadline=None,
    max_examples=40,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("dampedra")


def make_player(x0, v0, u):
    import dampedra

    return dampedra.Player(tuple(float(z) for z in x0), tuple(float(z) for z in v0), float(u))


def assert_clean_error(excinfo):
    """The error is a plain ValueError/TypeError, never a Rust panic."""
    exc = excinfo.value
    assert "panicked" not in str(exc)
    assert type(exc).__name__ != "PanicException"
    assert isinstance(exc, (ValueError, TypeError))


@pytest.fixture
def rng():
    return np.random.default_rng(20240531)
