"""Servo drive limits: bus voltage, continuous and peak current, PWM frequency, modulation.

PHYSICS.md section 3. SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Modulation schemes (PHYSICS.md section 2):
#: ``"half_bridge"``: the terminal voltage switches between 0 and V_bus at f_pwm;
#: ``"bipolar"``: between -V_bus and +V_bus at f_pwm (twice the swing);
#: ``"unipolar"``: H-bridge unipolar PWM, 0 and ±V_bus, ripple at 2·f_pwm.
MODULATIONS = ("half_bridge", "bipolar", "unipolar")


@dataclass(frozen=True)
class DriveParams:
    """A servo drive.

    Attributes
    ----------
    name : drive name.
    V_min, V_max : permitted bus voltage range [V].
    I_cont : continuous output current [A].
    I_peak : peak output current [A].
    t_peak : how long the peak current may last [s].
    f_pwm : PWM switching frequency [Hz].
    m_max : maximum modulation index (fraction of V_bus available at the motor) [-].
    modulation : one of :data:`MODULATIONS`.
    mass : drive mass [kg] (counted only when the drive rides on the actuator).
    source : provenance.
    """

    name: str
    V_min: float
    V_max: float
    I_cont: float
    I_peak: float
    t_peak: float
    f_pwm: float
    m_max: float = 0.95
    modulation: str = "half_bridge"
    mass: float = 0.0
    source: str = ""
