"""A package whose names are imported from their modules on first use (PEP 562), so that importing it is cheap.

``from cranectl.simulation.result import SimulationResult`` then loads the result's module and not the whole
simulation stage with CasADi: the figure process of ``cranectl simulate``, forked before CasADi and the model are
imported, needs NumPy and matplotlib only. A leaf module: it imports nothing of cranectl.
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Mapping
from typing import Any

__all__ = ["lazy_package"]


class _LazyPackage(types.ModuleType):
    """A package module whose exported names win over its submodules of the same name.

    The import system binds a submodule to its package's attribute once loaded (``cranectl.simulation.simulate``,
    the module); an eager ``from .simulate import simulate`` in the package rebound the name to the function. The
    exported object is bound instead, so both ways give the same names.
    """

    _exports: Mapping[str, str]

    def __setattr__(self, name: str, value: Any) -> None:
        exports = self.__dict__.get("_exports", {})
        if isinstance(value, types.ModuleType) and exports.get(name) == name and hasattr(value, name):
            value = getattr(value, name)
        super().__setattr__(name, value)

    def __getattr__(self, name: str) -> Any:
        exports = self.__dict__.get("_exports", {})
        if name in exports:
            value = getattr(importlib.import_module(f"{self.__name__}.{exports[name]}"), name)
            super().__setattr__(name, value)
            return value
        if name in self.__dict__.get("_subpackages", ()):
            return importlib.import_module(f"{self.__name__}.{name}")  # binds itself to this package
        raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")

    def __dir__(self) -> list[str]:
        names = self.__dict__
        return sorted({*names.get("_exports", {}), *names.get("_subpackages", ()), *names.get("_dir_extra", ())})


def lazy_package(
    package: str, exports: Mapping[str, str], subpackages: tuple[str, ...] = (), extra: tuple[str, ...] = ()
) -> None:
    """Make the package `package` (its ``__name__``) import its names from their modules on first use.

    Parameters
    ----------
    package : the package's ``__name__``; call this from its ``__init__``
    exports : name -> the module below `package` that defines it (e.g. ``"SimulationResult": "result"``)
    subpackages : names of subpackages (or modules) reachable as attributes, imported on first access
    extra : more names that ``dir()`` lists (names the package defines itself, e.g. ``__version__``)
    """
    module = sys.modules[package]
    module.__dict__["_exports"] = dict(exports)
    module.__dict__["_subpackages"] = tuple(subpackages)
    module.__dict__["_dir_extra"] = tuple(extra)
    module.__class__ = _LazyPackage
