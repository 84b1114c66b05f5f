"""The public helper the notebooks use instead of CasADi plumbing: `Crane.static_outputs`."""

from __future__ import annotations

import numpy as np
import pytest

import cranectl as cc
from cranectl.model.crane import Crane


def test_static_outputs_are_the_static_state(reference_crane: Crane) -> None:
    out = reference_crane.static_outputs()
    problem = reference_crane.problem
    g = problem.environment.gravity
    # the load hangs at rest: the rope carries its weight, eta = 1, and it hangs at the problem's height
    assert float(out["rope_force"]) == pytest.approx(problem.load.mass * g, rel=1e-8)
    assert float(out["eta"]) == pytest.approx(1.0, rel=1e-8)
    assert out["load"][2] == pytest.approx(problem.environment.ground_height + problem.initial.load_height, abs=1e-9)
    assert float(out["rope_free_length"]) == cc.rope_length(reference_crane)
    assert out["tip"].shape == (3,) and out["support_forces"].shape == (3, len(problem.supports.feet))
    np.testing.assert_allclose(out["support_forces"], reference_crane.static.support_forces, rtol=1e-9, atol=1e-6)


def test_the_curated_api_resolves_every_name_it_lists() -> None:
    # a name in __all__ that does not resolve (a renamed function, a lazy entry pointing at the wrong module)
    # breaks `from cranectl import *` and the documentation's API page
    for name in cc.__all__:
        assert getattr(cc, name) is not None, name
    listed = set(dir(cc))
    assert set(cc.__all__) <= listed
    assert not listed & {"importlib", "Any", "annotations"}
    assert cc.control.__name__ == "cranectl.control"
    assert cc.run_loop.__module__ == "cranectl.control.loop"
    assert cc.two_hump_ei.__module__ == "cranectl.drives.shaping"
