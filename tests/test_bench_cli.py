"""``sizing simulate`` and the plots (thin layer over sizing.bench)."""

import json
from pathlib import Path

import numpy as np

from sizing.bench import plots
from sizing.cli import main

UT = Path(__file__).parents[1] / "studies" / "ut_sea.toml"


def test_simulate_spec_json(capsys):
    assert main(["simulate", str(UT), "--experiment", "spec", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    m = out["metrics"]["spec"]
    assert out["designs"] == ["UT-SEA"]
    assert m["spec_torque_min"]["unit"] == "N*m"
    # hand calc: max joint speed = min(motor, DN, voltage limits) / (N_bs L_max); L_max = b = 0.025 m
    assert m["spec_speed_max"]["values"][0] < 2618.0 / (6283.19 * 0.025) + 1e-6


def test_simulate_table_and_bad_file(tmp_path, capsys):
    assert main(["simulate", str(UT), "-e", "spec"]) == 0
    text = capsys.readouterr().out
    assert "spec.spec_torque_min [N*m]" in text and "UT-SEA" in text
    bad = tmp_path / "bad.toml"
    bad.write_text(UT.read_text().replace("sprung_kg = 0.8", "sprung_kg = -1"))
    assert main(["simulate", str(bad), "-e", "spec"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "design.masses.sprung_kg" in err and "bad.toml" in err
    assert main(["simulate", str(UT), "-e", "nonsense"]) == 2


def test_plots_write_files(tmp_path):
    f = np.geomspace(1, 90, 20)
    s = 2j * np.pi * f
    H = 1 / (1 + s / 200 + (s / 150) ** 2)
    fr = {"freqs": f, "H_pid": H[None], "H_full": H[None] * 0.9, "H_o_full": H[None] * 0.5}
    assert plots.plot_force_response(fr, tmp_path / "fr.png", ["x"]).stat().st_size > 1000
    tr = {k: np.random.default_rng(0).normal(size=(100, 1)) for k in ("ref", "theta", "F_d", "F_k", "P_m", "P_out")}
    assert plots.plot_tracking(tr, tmp_path / "tr.png", "swing").stat().st_size > 1000
