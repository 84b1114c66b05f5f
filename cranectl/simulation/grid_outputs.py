"""The model's named outputs at every sample of a run, in blocks of one compiled map each."""

from __future__ import annotations

import casadi as ca
import numpy as np

from cranectl.model.crane_model import CraneModel

__all__ = ["grid_outputs"]

# Samples per evaluation: a map over 12,000 samples costs 0.12-0.25 s to build, one over 1,024 5 ms
BLOCK = 1024


def _stacked_map(model: CraneModel) -> ca.Function:
    """(x (2n, BLOCK), u (6, BLOCK), p) -> every output's entries stacked (column-major), one column per sample.

    One output matrix, written by CasADi straight into a NumPy array (`ca.Function.buffer`): converting the
    arguments to DM and 21 results back to NumPy cost four times the evaluation itself (0.1 s of a reference
    run, measured).
    """

    def build() -> ca.Function:
        x, u, p = model.outputs.mx_in()
        stacked = ca.vertcat(*[ca.vec(value) for value in model.outputs.call([x, u, p])])
        one = ca.Function("crane_outputs_stacked", [x, u, p], [stacked], ["x", "u", "p"], ["y"])
        return one.map("crane_outputs_block", "serial", BLOCK, [2], [])  # p (input 2) is shared by the samples

    return model.derived.get(("outputs_stacked", BLOCK), build)


def grid_outputs(model: CraneModel, states: np.ndarray, inputs: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    """The outputs of k samples by name: scalars (k,), vectors (k, 3), support_forces (k, 3, n_feet).

    Parameters
    ----------
    model : whose ``outputs`` are evaluated (compiled where the run was)
    states : (k, 2n) states
    inputs : (k, 6) drive inputs
    p : (n_p,) parameters
    """
    k = states.shape[0]
    fn = _stacked_map(model)
    n_blocks = -(-k // BLOCK)
    # C-ordered (samples, entries) arrays are the column-major (entries, samples) matrices CasADi reads and
    # writes; the last block repeats the last sample
    xs = np.empty((n_blocks * BLOCK, states.shape[1]))
    us = np.empty((n_blocks * BLOCK, inputs.shape[1]))
    xs[:k], xs[k:] = states, states[-1]
    us[:k], us[k:] = inputs, inputs[-1]
    ps = np.ascontiguousarray(p, dtype=float)
    stacked = np.empty((n_blocks * BLOCK, fn.size1_out(0)))
    buffer, evaluate = fn.buffer()
    buffer.set_arg(2, memoryview(ps))
    for start in range(0, n_blocks * BLOCK, BLOCK):
        block = slice(start, start + BLOCK)
        buffer.set_arg(0, memoryview(xs[block]))
        buffer.set_arg(1, memoryview(us[block]))
        buffer.set_res(0, memoryview(stacked[block]))
        evaluate()
    return _by_name(model, stacked[:k])


def _by_name(model: CraneModel, stacked: np.ndarray) -> dict[str, np.ndarray]:
    """The named outputs from their stacked entries (k, entries)."""
    k = stacked.shape[0]
    out: dict[str, np.ndarray] = {}
    column = 0
    for j, name in enumerate(model.outputs.name_out()):
        rows, cols = model.outputs.size_out(j)
        values = stacked[:, column : column + rows * cols]
        column += rows * cols
        if cols > 1:  # a matrix (support_forces, 3 x n_feet), stacked column by column
            out[name] = values.reshape(k, cols, rows).transpose(0, 2, 1)
        elif rows == 1:
            out[name] = values[:, 0]
        else:
            out[name] = values
    return out
