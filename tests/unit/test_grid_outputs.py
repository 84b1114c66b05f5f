"""The outputs on the grid, evaluated in blocks through CasADi's buffers, against one evaluation per sample."""

from __future__ import annotations

import numpy as np
import pytest

from cranectl.model.crane import Crane
from cranectl.simulation.compiled_model import fast_model
from cranectl.simulation.grid_outputs import BLOCK, grid_outputs


@pytest.mark.parametrize("compiled", [False, True], ids=["vm", "compiled"])
@pytest.mark.parametrize("k", [1, 7, BLOCK, BLOCK + 1, 2 * BLOCK + 5])
def test_block_outputs_are_the_sample_outputs(reference_crane: Crane, k: int, compiled: bool) -> None:
    static = reference_crane.static
    # the compiled outputs are those the simulation evaluates (with the ODE's Jacobian, as for CVODES)
    model = fast_model(reference_crane.model, True, jacobian=True).model if compiled else reference_crane.model
    rng = np.random.default_rng(k)
    # states about the static one, and inputs about the static inputs: each sample different
    states = static.x + 1e-3 * rng.normal(size=(k, model.n_states))
    inputs = static.u + 1e-3 * rng.normal(size=(k, model.n_inputs))
    out = grid_outputs(model, states, inputs, static.p)
    assert set(out) == set(model.outputs.name_out())
    for i in sorted({0, k // 2, k - 1}):  # first, middle and last sample (the last in the padded block)
        expected = model.named_outputs(states[i], inputs[i], static.p)
        for name, value in expected.items():
            want = np.array(value)
            got = out[name][i]
            if name == "support_forces":
                assert got.shape == want.shape  # (3, n_feet)
            else:
                want = want.ravel() if want.size > 1 else want.item()
            assert np.array_equal(got, want), (name, i)
    scalars = [name for name in out if model.outputs.size_out(name) == (1, 1)]
    assert all(out[name].shape == (k,) for name in scalars)
    assert out["load"].shape == (k, 3)
    assert out["support_forces"].shape == (k, 3, model.structure.n_feet)
