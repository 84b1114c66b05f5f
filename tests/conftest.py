"""Shared fixtures: the reference and the control crane, built once per test session; optional dependencies by
`optional`."""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import matplotlib
import pytest

matplotlib.use("Agg")

from cranectl.model.crane import Crane, build_crane
from cranectl.problem.files import load_default_problem, load_problem
from cranectl.problem.schema import Problem


@pytest.fixture(scope="session")
def reference_problem() -> Problem:
    return load_default_problem()


@pytest.fixture(scope="session")
def reference_crane(reference_problem: Problem) -> Crane:
    return build_crane(reference_problem)


@pytest.fixture(scope="session")
def control_problem() -> Problem:
    """The closed loop's problem (`cranectl control`'s default): the reference crane with luffing limits."""
    return load_problem(Path(__file__).resolve().parents[1] / "problems" / "dut0203_control.toml")


@pytest.fixture(scope="session")
def control_crane(control_problem: Problem) -> Crane:
    return build_crane(control_problem)


def in_ci() -> bool:
    """True where the environment variable CI is set (CI=true in CI), other than to "", "0", "false" or "no"."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def import_optional(name: str) -> ModuleType:
    """Import an optional dependency of a test (e.g. exudyn): skip the test where it is missing or not loadable,
    but fail it in CI, which installs the dev extra and with it every optional dependency: a skip there would
    pass silently what was never run."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        if in_ci():
            pytest.fail(f"{name} is not importable in CI (CI={os.environ['CI']!r}), where it is installed: {exc}")
        pytest.skip(f"could not import {name!r}: {exc}")


@pytest.fixture(scope="session")
def optional() -> Callable[[str], ModuleType]:
    """`import_optional` for tests: ``exudyn = optional("exudyn")``."""
    return import_optional
