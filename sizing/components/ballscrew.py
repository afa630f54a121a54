"""Ball screw: ratio (eq. 7), efficiency from lead angle, DN, static rating, L10 life, buckling.

PHYSICS.md section 4. SI units.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BallScrewParams:
    """One ball screw and nut.

    Attributes
    ----------
    name : catalog designation.
    lead : lead [m/rev].
    d_nominal : nominal diameter [m] (used for the lead angle and DN).
    d_root : root (minor) diameter [m] (buckling, shaft mass).
    Ca : dynamic load rating [N].
    C0a : static load rating [N].
    nut_length : nut length N [m].
    nut_mass : nut mass [kg].
    dn_limit : DN limit d[mm]·n[rpm] of the rotating part [mm·rpm].
    mu : rolling friction coefficient [-] (0.003-0.01).
    shaft_length : screw length B [m].
    source : provenance.
    """

    name: str
    lead: float
    d_nominal: float
    d_root: float
    Ca: float
    C0a: float
    nut_length: float
    nut_mass: float
    dn_limit: float = 70000.0
    mu: float = 0.005
    shaft_length: float = 0.1
    source: str = ""
