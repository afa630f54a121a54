"""Unit conversions used only at the edges (catalogs, CLI, reports). SI inside."""

import numpy as np

RPM = 2.0 * np.pi / 60.0          # rad/s per rpm
MM = 1e-3                         # m per mm
MH = 1e-3                         # H per mH
UH = 1e-6                         # H per uH
GCM2 = 1e-7                       # kg m^2 per g cm^2
KGF = 9.80665                     # N per kgf
G = 9.80665                       # standard gravity [m/s^2]


def rad_s_to_rpm(omega):
    """Angular speed [rad/s] -> [rpm]."""
    return np.asarray(omega) / RPM


def rpm_to_rad_s(n):
    """Angular speed [rpm] -> [rad/s]."""
    return np.asarray(n) * RPM
