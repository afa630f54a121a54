"""Out-of-sample check of the motor thermal model against the maxon datasheet.

The share of no-load loss that heats the motor is calibrated at the catalog edge from a
winding's own nominal point (sizing.catalog.calibrate_loss_heat). The honest check is on
a *different* winding of the same frame: calibrate on the EC-4pole 30 24 V winding
(MM_305013) and predict the 48 V winding's (MM_305015) continuous current at its nominal
speed, which the catalog gives as 3.68 A (MGDB edition; an older edition says 4.7 A).
"""

import dataclasses

import numpy as np
from numpy.testing import assert_allclose

from sizing import catalog
from sizing.components import motor as mm


def test_frame_calibration_predicts_sibling_winding_nominal_current():
    source = catalog.get_motor("MM_305013")          # calibrated on its own datasheet point
    target = catalog.get_motor("MM_305015", calibrate_losses=False)
    predicted_motor = dataclasses.replace(target, loss_heat_fraction=source.loss_heat_fraction)
    omega_N = mm.nominal_speed(target)              # (48 - 0.386*3.68)/0.0276 = 1687.7 rad/s
    predicted = mm.continuous_current(predicted_motor, omega_N)
    # measured: 3.93 A against 3.68 A, +6.7 %; the tolerance is 10 %, set before looking
    # at other frames: the two windings differ in copper fill and loss split.
    assert abs(predicted / target.I_nom - 1.0) < 0.10
    assert predicted != target.I_nom


def test_catalog_motor_reproduces_its_own_nominal_point_and_defaults_stay_physical():
    motor = catalog.get_motor("MM_305015")
    assert 0.0 < motor.loss_heat_fraction < 1.0
    assert_allclose(mm.continuous_current(motor, mm.nominal_speed(motor)), 3.68, rtol=1e-9)
    raw = catalog.get_motor("MM_305015", calibrate_losses=False)
    assert raw.loss_heat_fraction == 1.0
    # physical default (all loss heats the motor) is the conservative bound
    assert mm.continuous_current(raw, mm.nominal_speed(raw)) < 3.68


def test_batch_calibration_keeps_default_where_data_are_missing():
    df = catalog.load_motors()
    motors = catalog.motors_to_params(df)
    f = np.asarray(motors.loss_heat_fraction)
    assert f.shape == (len(df),)
    assert np.all((f >= 0) & (f <= 1))
    missing = ~np.isfinite(df["I_nom"].to_numpy(float)) | ~np.isfinite(df["Rth_ha"].to_numpy(float))
    assert np.all(f[missing] == 1.0)
