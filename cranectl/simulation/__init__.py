"""Simulation of the full model: the integration of one contact mode (stepper: RK4 and CVODES, compiled
C or the CasADi VM), contact events, the simulation loop, the immutable result.

Its names are imported from their modules on first use (`cranectl.lazy`)."""

from __future__ import annotations

from cranectl.lazy import lazy_package

# name -> the module that defines it
_EXPORTS = {
    "STATE_ONLY": "compiled_model",
    "FastModel": "compiled_model",
    "compiled_model": "compiled_model",
    "fast_model": "compiled_model",
    "ode_jacobian": "compiled_model",
    "with_ode_jacobian": "compiled_model",
    "ContactEvent": "result",
    "SimulationResult": "result",
    "METHODS": "simulate",
    "SimulationOptions": "simulate",
    "simulate": "simulate",
}

__all__ = sorted(_EXPORTS)
lazy_package(__name__, _EXPORTS)
