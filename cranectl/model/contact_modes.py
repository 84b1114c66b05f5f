"""The contact modes of the load (section 2.4) by number and name; the modes' equations are `cranectl.model.contact`.

A module of its own, without CasADi: a result's modes are read (`cranectl.simulation.result`) where no model is
built, e.g. in the process that draws the figures.
"""

from __future__ import annotations

__all__ = ["AIR", "MODE_NAMES", "SLIDE", "STICK"]

AIR, STICK, SLIDE = 0, 1, 2
MODE_NAMES = {AIR: "air", STICK: "stick", SLIDE: "slide"}
