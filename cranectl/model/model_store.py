"""The crane model's Functions kept on disk between processes, keyed by the code that builds them.

Building the symbolic model of the reference crane takes about 0.1 s, a tenth of a whole ``cranectl simulate``;
loading its four serialised Functions takes a fifth of that. A stored model is keyed by the SHA-256 of the source of
every module of `cranectl.model`, the structure and CasADi's version, so a change to the model's code, or another
CasADi, builds it anew. Files live beside the compiled libraries (`cranectl.compile_cache.cache_dir`) and are
written atomically; an unreadable file is built again and replaced.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import casadi as ca

from cranectl.atomic import atomic_write_text
from cranectl.compile_cache import cache_dir
from cranectl.model.coordinates import CoordinateLayout
from cranectl.model.crane_model import CraneModel, build_model
from cranectl.model.params import ParameterLayout, Structure

__all__ = ["model_key", "stored_model"]

# The Functions stored, in this order: the CraneModel fields that are CasADi Functions
_FUNCTIONS = ("dynamics", "residual", "ode", "outputs")


def _sources() -> list[Path]:
    return sorted(Path(__file__).parent.glob("*.py"))


def model_key(structure: Structure) -> str:
    """The identity of a model build: the model package's source, the structure and CasADi's version."""
    sources = _sources()
    digest = hashlib.sha256(repr(structure).encode())
    digest.update(ca.__version__.encode())
    for path in sources:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:20]


def _path(structure: Structure, directory: Path) -> Path:
    s = structure
    return directory / f"crane_model_f{s.n_feet}_y{s.modes_y}_z{s.modes_z}-{model_key(structure)}.casadi"


def _load(path: Path, structure: Structure) -> CraneModel | None:
    t_start = time.perf_counter()
    try:
        functions = ca.StringDeserializer(path.read_text()).unpack()
    except (OSError, RuntimeError, UnicodeDecodeError):  # missing, or not a complete serialisation
        return None
    if [f.name() for f in functions] != [f"crane_{name}" for name in _FUNCTIONS]:
        return None
    return CraneModel(
        structure=structure,
        coords=CoordinateLayout(structure.modes_y, structure.modes_z),
        params=ParameterLayout(structure),
        **dict(zip(_FUNCTIONS, functions, strict=True)),
        build_s=time.perf_counter() - t_start,
    )


def stored_model(structure: Structure, directory: Path | None = None) -> CraneModel:
    """The crane model of `structure`, loaded from the store, or built (`build_model`) and stored.

    Parameters
    ----------
    structure : Structure
    directory : where the models are stored (default `cranectl.compile_cache.cache_dir()`)

    Returns
    -------
    CraneModel
        Its ``build_s`` is the wall time of loading or of building, s.
    """
    if not _sources():  # installed without its sources: nothing to key a stored model by
        return build_model(structure)
    path = _path(structure, directory if directory is not None else cache_dir())
    model = _load(path, structure)
    if model is not None:
        return model
    model = build_model(structure)
    serializer = ca.StringSerializer()
    serializer.pack([getattr(model, name) for name in _FUNCTIONS])
    try:
        atomic_write_text(path, serializer.encode())
    except OSError:  # a read-only cache: built in every process
        pass
    return model
