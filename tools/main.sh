#!/usr/bin/env bash
# Install the project into .venv and run the main job: the UT-SEA motor envelope
# (paper Fig. 2) and the UT-SEA knee sizing study (70 N·m, 15 rad/s), results in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e .
mkdir -p out
.venv/bin/sizing envelope MM_305015 --voltage 48 --voltage 80 --inductance 0.082e-3 --plot out/envelope_MM_305015.png
.venv/bin/sizing run studies/ut_sea_knee.toml --out out/ut_sea_knee --workers "$(nproc)" --report-bench
