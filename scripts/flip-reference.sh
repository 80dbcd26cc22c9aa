#!/usr/bin/env bash
# Regenerates tests/data/flip/: the image pairs and NVIDIA's LDR-FLIP figures for them
# (reference.json, and whole maps for a few pairs), which tests/flip.rs checks the
# project's FLIP against; the linear PFM pairs and NVIDIA's HDR-FLIP figures in hdr/,
# and crops.json (FLIP of cropped pairs), which tests/score.rs checks `lightwave score`
# against. Needs python3 and PyPI; the tests themselves need neither.
#
#   bash scripts/flip-reference.sh                 # flip-evaluator 1.7, as recorded
#   FLIP_EVALUATOR=flip-evaluator bash scripts/flip-reference.sh   # the newest
#
# The venv lives in /tmp (FLIP_VENV to move it) and is reused when present.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${FLIP_VENV:-/tmp/lightwave-flip-venv}"
package="${FLIP_EVALUATOR:-flip-evaluator==1.7}"

if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check "$package" numpy pillow
"$venv/bin/python" "$root/scripts/flip-reference.py" "$root"
echo "now: cargo test --test flip -- --nocapture"
