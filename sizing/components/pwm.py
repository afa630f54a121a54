"""PWM current ripple (exact exponential RL solution) and the series inductor.

PHYSICS.md section 2. SI units.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class InductorParams:
    """A series inductor (per phase lead).

    Attributes
    ----------
    name : part or description.
    L : inductance [H].
    R_dc : DC resistance [Ω].
    I_sat : saturation current [A].
    mass : mass [kg].
    source : provenance (datasheet, or ``assumption: ...`` for a scaling-law estimate).
    """

    name: str
    L: float
    R_dc: float
    I_sat: float
    mass: float
    source: str = ""
