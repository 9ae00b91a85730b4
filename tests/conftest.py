"""Fixtures shared by the test modules: the default body model and its physical character."""

import pytest

from mocon.body import load_body_model
from mocon.character import build_character


@pytest.fixture(scope="session")
def body():
    return load_body_model("free")


@pytest.fixture(scope="session")
def char(body):
    return build_character(body)
