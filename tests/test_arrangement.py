"""Tests of sizing.components.arrangement (paper eqs. 1-6, second-order closed forms)."""

import numpy as np
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose

from sizing.components import arrangement as ar

# UT-SEA-like plant for the examples: k 277 kN/m [paper], m_k 131 kg (reflected rotor,
# 3.33e-6 * 6283^2), b_eff 2000 N s/m, b_b 1500 N s/m [assumption].
K, M, B_EFF, B_B = 277e3, 131.0, 2000.0, 1500.0


def test_range_of_motion():
    # B 150 mm, C 40 mm, N 33 mm: FSEA 110 mm; RFSEA 150 + 40 - 33 = 157 mm
    assert_allclose(ar.range_of_motion_fsea(0.15, 0.04), 0.11)
    assert_allclose(ar.range_of_motion_rfsea(0.15, 0.04, 0.033), 0.157)
    assert_allclose(ar.range_of_motion_rfsea(np.array([0.15, 0.2]), 0.04, 0.033), [0.157, 0.207])
    assert_allclose(ar.screw_length_fsea(ar.range_of_motion_fsea(0.15, 0.04), 0.04), 0.15)
    assert_allclose(ar.screw_length_rfsea(0.157, 0.04, 0.033), 0.15)


def test_polynomials_are_eqs_1_to_6():
    num, den = ar.spring_force_ratio_rfsea(M, B_EFF, K)
    assert_allclose(num, [0, 0, K]) and assert_allclose(den, [M, B_EFF, K])
    num, den = ar.motor_force_ratio_rfsea(M, B_EFF, B_B, K)
    assert_allclose(den, [M, B_EFF + B_B, K])
    num, den = ar.output_force_per_deflection_rfsea(M, B_EFF, K)
    assert_allclose(num, [M, B_EFF, K]) and assert_allclose(den, [0, 0, 1])


def test_dc_gains_are_one():
    funcs = [ar.spring_force_ratio_fsea(B_EFF, K), ar.spring_force_ratio_rfsea(M, B_EFF, K),
             ar.motor_force_ratio_fsea(M, B_EFF, K), ar.motor_force_ratio_rfsea(M, B_EFF, B_B, K)]
    for num, den in funcs:
        assert_allclose(ar.frequency_response(num, den, 0.0), 1.0)


def test_high_frequency_limits():
    f = 1e5  # far above the 7.3 Hz resonance
    w = 2 * np.pi * f
    H = ar.frequency_response(*ar.spring_force_ratio_fsea(B_EFF, K), f)
    assert_allclose(abs(H), K / w / B_EFF, rtol=1e-4)            # k / (j w b)
    H = ar.frequency_response(*ar.spring_force_ratio_rfsea(M, B_EFF, K), f)
    assert_allclose(abs(H), K / (M * w**2), rtol=1e-4)           # k / (m w^2)
    H = ar.frequency_response(*ar.motor_force_ratio_fsea(M, B_EFF, K), f)
    assert_allclose(abs(H), M * w / B_EFF, rtol=1e-4)            # grows like m w / b
    H = ar.frequency_response(*ar.motor_force_ratio_rfsea(M, B_EFF, B_B, K), f)
    assert_allclose(H, 1.0, rtol=1e-4)


def test_frequency_response_shapes_and_hand_value():
    # eq. 4 at f_n = sqrt(k/m)/2pi: H = k / (j w_n b) -> |H| = sqrt(k m) / b = sqrt(277e3*131)/2000 = 3.0118
    f_n = np.sqrt(K / M) / (2 * np.pi)
    H = ar.frequency_response(*ar.spring_force_ratio_rfsea(M, B_EFF, K), f_n)
    assert_allclose(H, -1j * np.sqrt(K * M) / B_EFF, rtol=1e-9)
    assert_allclose(abs(H), 3.0118, rtol=1e-4)
    m = np.array([50.0, 131.0, 300.0])
    freqs = np.array([0.0, 1.0, f_n, 100.0])
    H = ar.frequency_response(*ar.spring_force_ratio_rfsea(m, B_EFF, K), freqs)
    assert H.shape == (3, 4)
    assert_allclose(H[1, 2], -1j * np.sqrt(K * M) / B_EFF, rtol=1e-9)
    # matches numpy.polyval for each candidate
    for i, mi in enumerate(m):
        s = 2j * np.pi * freqs
        assert_allclose(H[i], np.polyval([0, 0, K], s) / np.polyval([mi, B_EFF, K], s))


def test_peak_closed_form_ut_sea_like():
    # zeta = 2000 / (2 sqrt(277e3*131)) = 2000 / 12047.7 = 0.166006; peak = 1/(2*0.166006*0.986125) = 3.05431
    assert_allclose(ar.damping_ratio(M, B_EFF, K), 0.166006, rtol=1e-5)
    assert_allclose(ar.rfsea_spring_force_peak(M, B_EFF, K), 3.05431, rtol=1e-4)
    assert_allclose(ar.rfsea_spring_force_peak_db(M, B_EFF, K), 20 * np.log10(3.05431), rtol=1e-4)
    # overdamped candidate: peak 1 (0 dB)
    peaks = ar.rfsea_spring_force_peak(np.array([M, M]), np.array([B_EFF, 1e5]), K)
    assert_allclose(peaks, [3.05431, 1.0], rtol=1e-4)


@settings(max_examples=40, deadline=None)
@given(st.floats(1.0, 500.0), st.floats(1e3, 1e6), st.floats(0.02, 2.0))
def test_peak_closed_form_matches_dense_grid(m, k, zeta):
    b = 2 * zeta * np.sqrt(k * m)
    f_n = np.sqrt(k / m) / (2 * np.pi)
    f = np.linspace(0.0, 3 * f_n, 200001)
    H = np.abs(ar.frequency_response(*ar.spring_force_ratio_rfsea(m, b, k), f))
    assert_allclose(ar.rfsea_spring_force_peak(m, b, k), H.max(), rtol=1e-6)
    if zeta < 1 / np.sqrt(2):
        assert_allclose(ar.rfsea_spring_force_peak_frequency_hz(m, b, k), f[np.argmax(H)], atol=3 * f_n / 2e5 * 2)


@given(st.floats(1.0, 500.0), st.floats(1e3, 1e6), st.floats(1.0, 1e4), st.floats(0.0, 1e4), st.floats(0.0, 200.0))
def test_rfsea_motor_ratio_at_most_one(m, k, b_eff, b_b, f):
    # eq. 6: the denominator has extra damping b_b >= 0, so |F_m/F_o| <= 1 at every frequency
    H = ar.frequency_response(*ar.motor_force_ratio_rfsea(m, b_eff, b_b, k), f)
    assert abs(H) <= 1 + 1e-9


def test_fsea_ratios_with_candidate_arrays():
    # eq. 3 at s = j w: |k/(j w b + k)|; b 2000, k 277e3, f 22.04 Hz -> w b = k -> 1/sqrt(2)
    f_corner = K / (2 * np.pi * B_EFF)
    b = np.array([B_EFF, B_EFF])
    H = ar.frequency_response(*ar.spring_force_ratio_fsea(b, K), np.array([0.0, f_corner]))
    assert H.shape == (2, 2)
    assert_allclose(np.abs(H), [[1.0, 1 / np.sqrt(2)]] * 2)
    # eq. 5 at the same corner, m_k = 0: (j w b + k)/(j w b + k) = 1
    H = ar.frequency_response(*ar.motor_force_ratio_fsea(np.zeros(2), b, K), f_corner)
    assert_allclose(H, [1.0, 1.0])
    num, den = ar.output_force_per_deflection_fsea(np.array([K, 2 * K]))
    assert_allclose(ar.frequency_response(num, den, 5.0), [K, 2 * K])
