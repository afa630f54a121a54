"""Brushless DC motor at any bus voltage: peak and continuous envelopes, thermal model, rewinding.

Phase-to-phase (terminal) equivalent circuit, SI units. See PHYSICS.md section 1.
Every field of the parameter dataclass may be a float or a numpy array (one entry
per candidate); all functions broadcast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ALPHA_CU = 0.0039  # temperature coefficient of copper resistance [1/K]


@dataclass(frozen=True)
class MotorParams:
    """One motor winding (or a batch of them, fields as arrays).

    Attributes
    ----------
    key : catalog key, e.g. ``"MM_305015"``.
    k_t : torque constant [N·m/A]; equals the back-EMF constant k_e [V·s/rad].
    R_25 : terminal (phase-to-phase) resistance at 25 °C [Ω].
    L : terminal inductance [H].
    J_rotor : rotor inertia [kg·m²].
    mass : motor mass [kg].
    omega_max : maximum permissible (mechanical) speed [rad/s].
    omega_nl : no-load speed at the rated voltage [rad/s].
    I_nl : no-load current at ``omega_nl`` [A].
    I_nom : catalog maximum continuous current [A].
    V_nom : rated (winding) voltage [V].
    Rth_wh : thermal resistance winding -> housing [K/W].
    Rth_ha : thermal resistance housing -> ambient [K/W].
    tau_w : winding thermal time constant [s].
    tau_h : motor (housing) thermal time constant [s].
    T_w_max : maximum winding temperature [°C].
    source : where the values come from (catalog edition, assumptions).
    """

    key: str
    k_t: float
    R_25: float
    L: float
    J_rotor: float
    mass: float
    omega_max: float
    omega_nl: float
    I_nl: float
    I_nom: float
    V_nom: float
    Rth_wh: float
    Rth_ha: float
    tau_w: float
    tau_h: float
    T_w_max: float
    source: str = ""
