"""Tests of sizing.components.linkage (paper Fig. 12, eqs. 10-12; UT-SEA b, c)."""

import numpy as np
from hypothesis import assume, given, strategies as st
from numpy.testing import assert_allclose

from sizing.components import linkage as lk
from sizing.components.ballscrew import motor_rad_per_metre

B, C = 0.025, 0.125  # UT-SEA [paper]


def test_ut_sea_at_90_deg():
    # r = sqrt(0.025^2 + 0.125^2) = 0.127475 m; L = 0.125*0.025/0.127475 = 0.0245145 m
    assert_allclose(lk.pushrod_length(np.pi / 2, B, C), 0.127475, rtol=1e-5)
    assert_allclose(lk.moment_arm(np.pi / 2, B, C), 0.0245145, rtol=1e-5)
    # reduction 6283.19 rad/m * 0.0245145 m = 154.03 motor rad per joint rad
    assert_allclose(lk.motor_to_joint_ratio(np.pi / 2, motor_rad_per_metre(3, 3e-3), B, C), 154.03, rtol=1e-4)
    th = np.array([np.pi / 2, np.pi / 2])
    assert_allclose(lk.moment_arm(th, np.array([B, B]), C), [0.0245145] * 2, rtol=1e-5)


def test_params_and_pushrod_length_limits():
    p = lk.LinkageParams(B, C)
    # theta = 0: r = c - b = 0.1 m; theta = pi: r = b + c = 0.15 m
    assert_allclose(lk.pushrod_length(np.array([0.0, np.pi]), p.b, p.c), [0.1, 0.15])


def test_best_angle_ut_sea():
    # cos theta* = b/c = 0.2 -> theta* = 78.463 deg; L(theta*) = b = 0.025 m
    assert_allclose(np.degrees(lk.best_angle(B, C)), 78.4630, rtol=1e-5)
    assert_allclose(lk.moment_arm(lk.best_angle(B, C), B, C), B, rtol=1e-9)
    assert_allclose(lk.best_angle(np.array([B, C]), np.array([C, B])), [np.arccos(0.2)] * 2)
    assert_allclose(lk.max_moment_arm(np.array([B, 0.2]), C), [B, C])


def test_joint_range_and_stroke_ut_sea():
    # 90 deg centred on 78.463 deg: 33.463 .. 123.463 deg
    lo, hi = lk.joint_range_centred(B, C, np.radians(90))
    assert_allclose(np.degrees([lo, hi]), [33.4630, 123.4630], rtol=1e-5)
    # r(33.463) = sqrt(0.01625 - 0.00625 cos 33.463) = sqrt(0.01625 - 0.0052142) = 0.105051
    # r(123.463) = sqrt(0.01625 + 0.00625*0.551318) = sqrt(0.0196957) = 0.140342 ; stroke 0.035291 m
    assert_allclose(lk.stroke(lo, hi, B, C), 0.035291, rtol=1e-4)
    assert_allclose(lk.stroke(np.array([lo, 0.0]), np.array([hi, np.pi]), B, C), [0.035291, 0.05], rtol=1e-4)


def test_gravity_and_joint_dynamics():
    # 4.5 kg at 0.23 m, horizontal (theta + phi = 0): -4.5*9.80665*0.23 = -10.1499 N m
    assert_allclose(lk.gravity_torque(0.0, 4.5, 0.23, 0.0), -10.14988, rtol=1e-6)
    assert_allclose(lk.gravity_torque(np.array([0.0, np.pi / 2]), 4.5, 0.23, 0.0), [-10.14988, 0.0],
                    rtol=1e-6, atol=1e-12)
    # J_a 0.014, B_a 0.1 (bench arm [later model]): 0.014*10 + 0.1*2 + 0 = 0.34 N m
    assert_allclose(lk.joint_dynamics_torque(np.pi / 2, 2.0, 10.0, 0.014, 0.1, 4.5, 0.23, 0.0), 0.34, atol=1e-12)


def test_torque_speed_and_inverse():
    # 2000 N at 90 deg: 2000*0.0245145 = 49.029 N m; 15 rad/s -> 0.36772 m/s
    assert_allclose(lk.joint_torque(2000.0, np.pi / 2, B, C), 49.029, rtol=1e-4)
    assert_allclose(lk.actuator_speed(np.array([15.0, -15.0]), np.pi / 2, B, C), [0.367718, -0.367718], rtol=1e-5)
    assert_allclose(lk.actuator_force_for_torque(49.029, np.pi / 2, B, C), 2000.0, rtol=1e-4)


lengths = st.floats(0.005, 0.3)


@given(lengths, lengths, st.floats(0.05, np.pi - 0.05))
def test_moment_arm_equals_dr_dtheta(b, c, theta):
    h = 1e-6
    dr = (lk.pushrod_length(theta + h, b, c) - lk.pushrod_length(theta - h, b, c)) / (2 * h)
    assert_allclose(lk.moment_arm(theta, b, c), dr, rtol=1e-5, atol=1e-9)


@given(lengths, lengths, st.floats(0.0, np.pi))
def test_moment_arm_never_exceeds_best(b, c, theta):
    assume(abs(b - c) > 1e-3)  # b = c, theta = 0 is the singular r = 0 pose
    assert lk.moment_arm(theta, b, c) <= lk.max_moment_arm(b, c) * (1 + 1e-9)


@given(lengths, lengths, st.floats(0.1, 2.0))
def test_stroke_equals_integral_of_moment_arm(b, c, span):
    assume(abs(b - c) > 0.1 * max(b, c))  # keep the range away from the singular r = 0 pose
    lo, hi = lk.joint_range_centred(b, c, span)
    th = np.linspace(lo, hi, 4001)
    L = lk.moment_arm(th, b, c)
    integral = np.sum((L[1:] + L[:-1]) / 2 * np.diff(th))
    assert_allclose(lk.stroke(lo, hi, b, c), integral, rtol=1e-4, atol=1e-9)
