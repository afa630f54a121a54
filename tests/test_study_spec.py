"""Study files: schema, validation messages (file, key, value, line), overrides, CLI exit code."""

from pathlib import Path

import numpy as np
import pytest

from sizing.cli import main
from sizing.errors import InputError
from sizing.study.spec import SCHEMA, apply_overrides, load_study, parse_override, schema_markdown

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "studies" / "small_example.toml"
KNEE = ROOT / "studies" / "ut_sea_knee.toml"


def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _small_text():
    return SMALL.read_text()


def test_small_example_loads_with_si_values():
    s = load_study(SMALL)
    assert s.name == "small_example"
    assert s.requirements.peak_torque == 70.0
    assert s.requirements.range_of_motion == pytest.approx(np.pi / 2)
    # default torque-speed points: [peak torque, 0] and [0, max speed]
    np.testing.assert_allclose(s.requirements.points, [[70.0, 0.0], [0.0, 15.0]])
    assert s.design.bus_voltages == (48.0, 80.0)
    assert s.design.linkage_b == (0.015, 0.04)
    assert list(s.design.motors["key"]) == ["MM_305015"]
    assert len(s.hash) == 16


def test_knee_study_contains_the_ut_sea_parts():
    s = load_study(KNEE)
    assert "MM_305015" in set(s.design.motors["key"])
    assert 80.0 in s.design.bus_voltages and 48.0 in s.design.bus_voltages
    assert "Elmo Ocarina 15/100" in set(s.design.drives["name"])
    assert "UT-SEA die spring" in s.design.springs
    assert "RFSEA" in s.design.arrangements
    assert s.design.belt_ratio[0] <= 3.0 <= s.design.belt_ratio[1]
    assert s.design.linkage_b[0] <= 0.025 <= s.design.linkage_b[1]
    assert s.design.linkage_c[0] <= 0.125 <= s.design.linkage_c[1]


def test_unknown_key_suggests_and_names_file_key_value_line(tmp_path):
    text = _small_text().replace("bus_voltages = [48, 80]", "bus_voltage = [48, 80]")
    p = _write(tmp_path, text)
    with pytest.raises(InputError) as e:
        load_study(p)
    msg = str(e.value)
    assert str(p) in msg and "design.bus_voltage" in msg and "did you mean 'bus_voltages'" in msg
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if ln.startswith("bus_voltage ="))
    assert e.value.line == line and f":{line}" in msg


def test_unknown_section(tmp_path):
    p = _write(tmp_path, _small_text().replace("[limits]", "[limit]"))
    with pytest.raises(InputError, match="did you mean 'limits'"):
        load_study(p)


@pytest.mark.parametrize("old,new,words", [
    ("peak_joint_torque_Nm = 70.0", 'peak_joint_torque_Nm = "70"', "expected a number"),
    ("peak_joint_torque_Nm = 70.0", "peak_joint_torque_Nm = -70.0", "must be > 0"),
    ("linkage_b = [0.015, 0.04]", "linkage_b = [0.04, 0.015]", "inverted range"),
    ("belt_ratio = [1.5, 5.0]", "belt_ratio = [0.0, 5.0]", "> 0"),
    ("verify = true", "verify = 1", "true or false"),
    ('arrangements = ["RFSEA", "FSEA"]', 'arrangements = ["RFSEA", "FSAE"]', "did you mean 'FSEA'"),
    ('motors = ["MM_305015"]', 'motors = ["MM_30501"]', "did you mean 'MM_305015'"),
    ('objectives = ["min_mass", "max_continuous_torque"]', 'objectives = ["min_mas"]', "did you mean"),
    ("range_of_motion_deg = 90.0", "range_of_motion_deg = 200.0", "< 180"),
])
def test_bad_values_raise_one_line_errors(tmp_path, old, new, words):
    assert old in _small_text()
    p = _write(tmp_path, _small_text().replace(old, new))
    with pytest.raises(InputError) as e:
        load_study(p)
    assert words in str(e.value)
    assert "\n" not in str(e.value)
    assert str(p) in str(e.value)


def test_empty_design_space(tmp_path):
    text = _small_text().replace('motors = ["MM_305015"]',
                                 'motors = ["MM_305015"]\nmotor_filter = "mass_kg>=5"')
    with pytest.raises(InputError, match="empty design space") as e:
        load_study(_write(tmp_path, text))
    assert e.value.key == "design.motor_filter"
    text = _small_text().replace('inductors = ["none", "UT-SEA series inductor 0.082 mH"]', "inductors = []")
    with pytest.raises(InputError, match="empty design space"):
        load_study(_write(tmp_path, text))


def test_missing_required_key(tmp_path):
    text = _small_text().replace("max_joint_speed_rad_s = 15.0       # [paper]\n", "")
    with pytest.raises(InputError, match="required key missing") as e:
        load_study(_write(tmp_path, text))
    assert e.value.key == "requirements.max_joint_speed_rad_s"


def test_sized_parts_need_their_limits(tmp_path):
    text = _small_text().replace("max_ripple_A = 5.0", "").replace(
        'inductors = ["none", "UT-SEA series inductor 0.082 mH"]', 'inductors = ["sized"]')
    with pytest.raises(InputError, match="max_ripple_A"):
        load_study(_write(tmp_path, text))
    text = _small_text().replace("spring_stiffness = [100e3, 600e3]", "")
    with pytest.raises(InputError, match="spring_stiffness"):
        load_study(_write(tmp_path, text))


def test_overrides_are_toml_values_and_change_the_hash():
    assert parse_override("design.bus_voltages=[48]") == (["design", "bus_voltages"], [48])
    assert parse_override("study.name=abc") == (["study", "name"], "abc")
    with pytest.raises(InputError):
        parse_override("bus_voltages=[48]")
    base = load_study(SMALL)
    s48 = load_study(SMALL, overrides=["design.bus_voltages=[48]"])
    assert s48.design.bus_voltages == (48.0,)
    assert s48.hash != base.hash
    assert s48.overrides == ("design.bus_voltages=[48]",)
    raw, keys = apply_overrides({"a": {"b": 1}}, ["a.b=2", "a.c='x'"])
    assert raw == {"a": {"b": 2, "c": "x"}} and keys == ["a.b", "a.c"]
    with pytest.raises(InputError, match="design.bus_voltage"):
        load_study(SMALL, overrides=["design.bus_voltage=[48]"])


def test_dict_source_and_duty_cycle(tmp_path):
    import tomllib
    raw = tomllib.loads(_small_text())
    csv = tmp_path / "duty.csv"
    csv.write_text("time_s,angle_rad,torque_Nm\n0,1.0,0\n0.5,1.2,30\n1.0,1.0,0\n")
    raw["requirements"]["duty_cycle_csv"] = str(csv)
    raw["requirements"]["torque_speed_points"] = [[70.0, 0.0], [30.0, 10.0], [0.0, 15.0]]
    s = load_study(raw)
    assert s.file == "<dict>" and len(s.requirements.duty_cycle) == 3
    # samples (|tau|, |d angle/dt|): (0, 0.4), (30, 0), (0, 0.4); hull: (30, 0) and (0, 0.4)
    pts = {tuple(p) for p in np.round(s.requirements.points, 9)}
    assert {(70.0, 0.0), (30.0, 10.0), (0.0, 15.0), (30.0, 0.0), (0.0, 0.4)} == pts
    # RMS of a triangle 0 -> 30 -> 0 N·m: 30/sqrt(3) (trapezoid rule on 3 samples: 30/sqrt(2))
    assert s.requirements.continuous_torque == pytest.approx(30 / np.sqrt(2))
    assert s.requirements.range_of_motion == pytest.approx(np.pi / 2)
    csv.write_text("t,angle_rad,torque_Nm\n0,1,0\n")
    with pytest.raises(InputError, match="time_s"):
        load_study(raw)


def test_schema_is_documented():
    doc = (ROOT / "docs" / "study.md").read_text()
    for section, keys in SCHEMA.items():
        for key in keys:
            assert f"`{section}.{key}`" in doc, f"{section}.{key} missing from docs/study.md"
    assert schema_markdown().count("\n") > 20


def test_cli_bad_key_exits_2_with_one_line(capsys):
    rc = main(["run", str(SMALL), "--set", "design.bus_voltage=[48]"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "design.bus_voltage" in err and "did you mean" in err
