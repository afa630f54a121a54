"""Discrete filters (Tustin) and the gain rule (sizing.bench.control)."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import signal

from sizing.bench import control as ctl
from sizing.design import load_design, plant_parameters

T = 1e-3


def _H(coeffs, f):
    b0, b1, b2, a1, a2 = (np.atleast_1d(c) for c in coeffs)
    z = np.exp(-1j * 2 * np.pi * np.asarray(f) * T)
    return (b0 + b1 * z + b2 * z**2) / (1 + a1 * z + a2 * z**2)


def test_tustin_matches_scipy_bilinear():
    num, den = (2.0, 3.0, 5.0), (1.0, 0.7, 40.0)
    b, a = signal.bilinear(num, den, fs=1 / T)
    c = ctl.tustin_biquad(num, den, T)
    np.testing.assert_allclose([c[0], c[1], c[2]], b / a[0], rtol=1e-12)
    np.testing.assert_allclose([c[3], c[4]], a[1:] / a[0], rtol=1e-12)


@given(fc=st.floats(1.0, 300.0))
@settings(max_examples=30, deadline=None)
def test_q_filter_prewarped_cutoff_is_exactly_minus_3db(fc):
    wc = 2 * np.pi * fc
    q = ctl.q_filter(np.array([wc]), T)
    assert abs(_H(q, [0.0])[0]) == pytest.approx(1.0, abs=1e-9)
    assert 20 * np.log10(abs(_H(q, [fc])[0])) == pytest.approx(-3.0103, abs=1e-3)
    # second-order Butterworth (eq. 9): phase -90 deg at the cut-off
    assert np.degrees(np.angle(_H(q, [fc])[0])) == pytest.approx(-90.0, abs=1e-6)


def test_inverse_pc_q_times_pc_is_q():
    m, b, k, wc = 10.0, 800.0, 276e3, 2 * np.pi * 40
    f = np.array([1.0, 10.0, 30.0])
    inv = ctl.inverse_pc_q(m, b, k, wc, T)
    # continuous check through the prewarped map at the cut-off: (P^-1 Q) P = Q
    s_w = 1j * 2 * np.pi * f
    K = wc / np.tan(wc * T / 2)
    z = np.exp(1j * 2 * np.pi * f * T)
    s = K * (z - 1) / (z + 1)
    Pc = k / (m * s**2 + b * s + k)
    Q = 1 / ((s / wc) ** 2 + 1.4142135623730951 * s / wc + 1)
    np.testing.assert_allclose(_H(inv, f) * Pc, Q, rtol=1e-10)
    assert s_w.shape == f.shape


def test_biquad_step_and_reset_steady_state():
    q = ctl.Biquad(ctl.q_filter(np.array([2 * np.pi * 20.0, 2 * np.pi * 5.0]), T), 2)
    q.reset(np.array([3.0, -2.0]))
    for _ in range(5):
        y = q.step(np.array([3.0, -2.0]))
    np.testing.assert_allclose(y, [3.0, -2.0], rtol=1e-12)
    q2 = ctl.Biquad(ctl.q_filter(np.array([2 * np.pi * 20.0]), T), 1)
    ys = [q2.step(np.array([1.0]))[0] for _ in range(2000)]
    assert ys[-1] == pytest.approx(1.0, rel=1e-9)


@pytest.fixture(scope="module")
def plant():
    return plant_parameters(load_design(Path(__file__).parents[1] / "studies" / "ut_sea.toml"))


def test_rule_meets_its_phase_margin_exactly(plant):
    rule = ctl.GainRule()
    Kp, Kd, w_d = ctl.force_pid_rule(plant, T, rule)
    tau = 1.5 * T
    w = np.deg2rad(rule.delay_phase_deg) / tau
    s = 1j * w
    G = plant.N_bs * plant.eta_f * plant.k_t * plant.k
    L = G * (Kp + Kd * s / (1 + s / w_d)) * np.exp(-s * tau) / (plant.m_k * s**2 + plant.b_eff * s + plant.k)
    assert abs(L[0]) == pytest.approx(1.0, rel=1e-9)
    assert np.degrees(np.angle(L[0])) + 180 == pytest.approx(rule.pm_deg, abs=1e-6)
    assert Kp[0] > 0 and Kd[0] >= 0


@given(scale_m=st.floats(0.2, 5.0), scale_k=st.floats(0.3, 3.0))
@settings(max_examples=25, deadline=None)
def test_rule_gains_nonnegative_and_cutoffs_below_nyquist(plant, scale_m, scale_k):
    from dataclasses import replace
    p = replace(plant, m_s=plant.m_s * scale_m, k_s=plant.k_s * scale_k, k=plant.k * scale_k)
    c = ctl.design_controller(p, T)
    for w in (c.w_td, c.w_ff, c.w_m, c.w_p, c.w_pd):
        assert np.all(w > 0) and np.all(w <= 0.5 * np.pi / T + 1e-9)
    assert np.all(c.Kp >= 0) and np.all(c.Kd >= 0)


def test_paper_option_keeps_paper_values(plant):
    c = ctl.design_controller(plant, T, gains="paper")
    assert c.Kp[0] == 0.072 and c.Kd[0] == 0.0
    hz = np.array([c.w_td[0], c.w_ff[0], c.w_m[0], c.w_p[0], c.w_pd[0]]) / (2 * np.pi)
    np.testing.assert_allclose(hz, [60, 20, 20, 10, 35])
