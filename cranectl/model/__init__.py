"""The crane model: kinematics, the generic Lagrange machinery, parameters, the modal jib, the names of its
coordinates, inputs and outputs, its energies, the crane's named CasADi Functions (with what is derived from them,
kept with each model), ground contact and the static state. It knows no solver and no drive.

Its names are imported from their modules on first use (`cranectl.lazy`)."""

from __future__ import annotations

from cranectl.lazy import lazy_package

# name -> the module that defines it
_EXPORTS = {
    "AIR": "contact",
    "EVENT_NAMES": "contact",
    "MODE_NAMES": "contact",
    "SLIDE": "contact",
    "STICK": "contact",
    "V_STOP": "contact",
    "ContactFunctions": "contact",
    "apply_switch": "contact",
    "contact_functions": "contact",
    "impact": "contact",
    "initial_mode": "contact",
    "mode_after": "contact",
    "touchdown_values": "contact",
    "INPUT_INDEX": "coordinates",
    "INPUT_NAMES": "coordinates",
    "OUTPUT_SHAPES": "coordinates",
    "CoordinateLayout": "coordinates",
    "input_indices": "coordinates",
    "Crane": "crane",
    "build_crane": "crane",
    "model_for": "crane",
    "problem_modes": "crane",
    "CraneModel": "crane_model",
    "build_model": "crane_model",
    "DerivedCache": "derived",
    "apply": "kinematics",
    "pseudo_inertia": "kinematics",
    "rot_x": "kinematics",
    "rot_y": "kinematics",
    "rot_z": "kinematics",
    "time_derivative": "kinematics",
    "transl": "kinematics",
    "EquationsOfMotion": "lagrange",
    "MassElement": "lagrange",
    "equations_of_motion": "lagrange",
    "particle": "lagrange",
    "rigid_body": "lagrange",
    "JibModes": "modal",
    "PlaneModes": "modal",
    "Section": "modal",
    "beam_matrices": "modal",
    "jib_modes": "modal",
    "ParamEntry": "params",
    "ParameterLayout": "params",
    "Structure": "params",
    "parameter_values": "params",
    "structure_of": "params",
    "StaticsError": "statics",
    "StaticState": "statics",
    "static_equilibrium": "statics",
    "static_state": "statics",
}

__all__ = sorted(_EXPORTS)
lazy_package(__name__, _EXPORTS)
