#!/usr/bin/env bash
# Install the project into .venv and run the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e .
.venv/bin/sizing envelope MM_305015 --voltage 48 --voltage 80 --inductance 0.082e-3 --plot out/envelope_MM_305015.png
