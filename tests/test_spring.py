"""Tests of sizing.components.spring (Shigley closed forms, UT-SEA figures)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose

from sizing.components import spring as sp
from sizing.errors import InputError


def test_helical_rate_hand_calculation():
    # d 2 mm, D 16 mm, n_a 10, G 79.3 GPa:
    # k = 79.3e9 * (2e-3)^4 / (8 * (16e-3)^3 * 10) = 1.2688 / 3.2768e-4 = 3872.07 N/m
    assert_allclose(sp.helical_rate(2e-3, 16e-3, 10), 3872.07, rtol=1e-5)
    assert_allclose(sp.helical_rate(2e-3, 16e-3, np.array([10, 20])), [3872.07, 1936.04], rtol=1e-5)


def test_wahl_factor_and_shear_stress():
    # C = 8: 31/28 + 0.615/8 = 1.107143 + 0.076875 = 1.184018
    assert_allclose(sp.wahl_factor(8.0), 1.184018, rtol=1e-6)
    # F 100 N, d 2 mm, D 16 mm: 1.184018 * 8*100*0.016 / (pi 8e-9) = 603.015 MPa
    assert_allclose(sp.shear_stress(100.0, 2e-3, 16e-3), 603.015e6, rtol=1e-5)
    assert_allclose(sp.shear_stress(np.array([100.0, 50.0]), 2e-3, 16e-3), [603.015e6, 301.508e6], rtol=1e-5)
    assert_allclose(sp.max_force_for_stress(603.015e6, 2e-3, 16e-3), 100.0, rtol=1e-5)


def test_music_wire_strength_shigley():
    # S_ut = 2211 / 2^0.145 MPa = 2211 / 1.105730 = 1999.58 MPa; allowable 0.45 -> 899.81 MPa
    assert_allclose(sp.ultimate_tensile_strength(2e-3), 1999.58e6, rtol=1e-5)
    assert_allclose(sp.allowable_shear_stress(np.array([2e-3, 1e-3])), [899.81e6, 0.45 * 2211e6], rtol=1e-5)


def test_solid_height_mass_and_end_types():
    # n_a 10 squared-ground: n_t 12, L_s = 2 mm * 12 = 24 mm; plain: n_t 10, L_s = 2 mm * 11 = 22 mm
    assert_allclose(sp.solid_height(2e-3, sp.total_coils(10, "squared_ground")), 24e-3)
    assert_allclose(sp.solid_height(2e-3, sp.total_coils(10, "plain"), "plain"), 22e-3)
    # mass = 7850 pi^2 (2e-3)^2 0.016 * 12 / 4 = 0.0148755 kg
    assert_allclose(sp.spring_mass(2e-3, 16e-3, np.array([12.0, 6.0])), [0.0148755, 0.00743775], rtol=1e-5)
    with pytest.raises(InputError):
        sp.total_coils(10, "closed")


def test_helical_spring_dataclass_properties():
    s = sp.HelicalSpring(d=2e-3, D=16e-3, n_a=10.0)
    assert_allclose(s.rate, 3872.07, rtol=1e-5)
    assert_allclose(s.mass, 0.0148755, rtol=1e-5)
    assert_allclose(s.solid_height, 24e-3)
    assert_allclose(s.max_force, 100.0 * 899.81 / 603.015, rtol=1e-5)


def test_ut_sea_pair_stiffness():
    # paper: 138 N/mm each, preloaded pair -> 276 N/mm (the paper rounds to 277)
    assert_allclose(sp.preloaded_pair_stiffness(138e3), 276e3)
    assert_allclose(sp.preloaded_pair_stiffness(np.array([138e3, 50e3])), [276e3, 100e3])


def test_pair_force_range_hand_calculation():
    # k 138 N/mm, x_p 5 mm, x_max 15 mm: contact lost at 2*138e3*0.005 = 1380 N, 5 mm;
    # at travel x_max - x_p = 10 mm: loaded spring at 15 mm -> 138e3 * 0.015 = 2070 N
    r = sp.pair_force_range(138e3, 5e-3, 15e-3)
    assert_allclose(r, (1380.0, 5e-3, 2070.0, 10e-3))
    r = sp.pair_force_range(np.array([138e3, 138e3]), np.array([5e-3, 10e-3]), 15e-3)
    # second: travel 5 mm < x_p: still both in contact: 2*138e3*0.005 = 1380 N
    assert_allclose(r.force_max, [2070.0, 1380.0])
    assert_allclose(sp.pair_force(np.array([-2e-3, 2e-3, 8e-3]), 138e3, 5e-3), [-552.0, 552.0, 1794.0])


def test_energy_resonance_resolution():
    # 1380^2 / (2 * 276e3) = 3.45 J
    assert_allclose(sp.stored_energy(1380.0, np.array([276e3, 138e3])), [3.45, 6.9])
    # sqrt(276e3 / 100) = 52.536 rad/s = 8.3613 Hz
    assert_allclose(sp.resonance_angular_frequency(276e3, 100.0), 52.5357, rtol=1e-5)
    assert_allclose(sp.resonance_frequency_hz(276e3, np.array([100.0])), [8.36131], rtol=1e-5)
    # UT-SEA sensor: 277e3 * 2 pi 0.005 / 20000 = 0.43511 N per count (r = 5 mm assumed)
    assert_allclose(sp.force_resolution(277e3, 20000, 5e-3), 0.435111, rtol=1e-5)
    assert_allclose(sp.force_resolution(np.array([276e3, 277e3]), 20000, 5e-3), [0.433540, 0.435111], rtol=1e-5)


def _check_design(r, k, F, y, D_max):
    s = r.spring
    assert_allclose(sp.helical_rate(s.d, s.D, s.n_a, s.G), k, rtol=1e-9)
    assert np.all(r.outer_diameter <= D_max * (1 + 1e-12))
    y_work = np.maximum(y, F / k)
    assert np.all(sp.shear_stress(1.15 * k * y_work, s.d, s.D) <= s.allowable_stress * (1 + 1e-12))
    assert np.all(r.free_length >= s.solid_height + 1.15 * y_work - 1e-12)


def test_size_helical_spring_meets_requirements_and_is_lightest_on_grid():
    k, F, y, D_max = 20e3, 400.0, 0.015, 0.03
    r = sp.size_helical_spring(k, F, y, D_max)
    assert bool(r.feasible)
    _check_design(r, k, F, y, D_max)
    # brute force on the same grid (plain loops, test only)
    best = np.inf
    for d in sp.STANDARD_WIRE_DIAMETERS:
        for C in np.linspace(4, 12, 81):
            D = C * d
            n_a = sp.G_MUSIC_WIRE * d**4 / (8 * D**3 * k)
            L0 = sp.solid_height(d, n_a + 2) + 1.15 * max(y, F / k)
            if (D + d <= D_max and n_a >= 3 and L0 < 5.26 * D
                    and sp.shear_stress(1.15 * k * max(y, F / k), d, D) <= sp.allowable_shear_stress(d)):
                best = min(best, sp.spring_mass(d, D, n_a + 2))
    assert_allclose(r.mass, best)


def test_size_helical_spring_array_and_infeasible():
    r = sp.size_helical_spring(np.array([20e3, 20e3, 1e9]), 400.0, 0.015, 0.03)
    assert_allclose(r.mass[0], r.mass[1])
    assert list(r.feasible) == [True, True, False]
    assert np.isnan(r.mass[2]) and np.isnan(r.spring.d[2])


def test_size_chrome_silicon_ut_sea_spring_is_feasible():
    # UT-SEA spring 138 N/mm, 2800 N (70 N m / b = 0.025 m), guided, OD <= 50 mm, ID >= 14 mm
    r = sp.size_helical_spring(138e3, 2800.0, 2800.0 / 138e3, 0.05, D_inner_min=0.014, check_buckling=False,
                               G=sp.G_CHROME_SILICON, wire_diameters=sp.CHROME_SILICON_WIRE_DIAMETERS,
                               strength_A=sp.CHROME_SILICON_A, strength_m=sp.CHROME_SILICON_M,
                               allowable_fraction=sp.CHROME_SILICON_FRACTION)
    assert bool(r.feasible)
    # energy bound: mass >= stored energy / (tau^2 / (4 G rho)) for the working coils
    tau = r.spring.allowable_stress
    assert r.mass > sp.stored_energy(2800.0, 138e3) / (tau**2 / (4 * sp.G_CHROME_SILICON * 7850))


@settings(max_examples=30, deadline=None)
@given(st.floats(5e3, 100e3), st.floats(50.0, 500.0), st.floats(2e-3, 20e-3))
def test_sized_springs_meet_requirements(k, F, y):
    r = sp.size_helical_spring(k, F, y, 0.04)
    if r.feasible:
        _check_design(r, k, F, y, 0.04)


@given(st.floats(1e3, 1e6), st.floats(1e-4, 1e-2), st.floats(0.0, 2.0))
def test_pair_force_continuous_and_monotonic(k, x_p, frac):
    x = frac * 2 * x_p
    eps = 1e-9 * x_p
    assert sp.pair_force(x + eps, k, x_p) >= sp.pair_force(x, k, x_p)
    assert_allclose(sp.pair_force(x_p + eps, k, x_p), sp.pair_force(x_p - eps, k, x_p), rtol=1e-6)
    assert_allclose(sp.pair_force(-x, k, x_p), -sp.pair_force(x, k, x_p))
