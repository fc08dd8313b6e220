#!/usr/bin/env bash
# Builds a non-editable wheel of this checkout, installs it into a fresh virtual environment and flies the
# shipped scenario thesis/case2 for 1 s from a folder outside the repository (models and scenarios must
# come from the wheel).  Use: tools/check_wheel.sh   (or make check-wheel)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
python=${PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$python" -m venv "$work/venv"
"$work/venv/bin/python" -m pip install --quiet --upgrade pip
"$work/venv/bin/python" -m pip wheel --quiet --no-deps "$root" -w "$work/dist"
"$work/venv/bin/python" -m pip install --quiet "$work"/dist/mjdmc-*.whl
cd "$work"
MUJOCO_GL=disable "$work/venv/bin/mjdmc" run thesis/case2 --duration 1 --out "$work/out" --quiet
"$work/venv/bin/python" - "$work/out/metrics.json" <<'PY'
import json, sys
import mjdmc.resources as r
m = json.load(open(sys.argv[1]))
assert m["scenario"] == "case2" and m["duration_s"] == 1.0, m
assert "site-packages" in str(r.quad_model()), r.quad_model()
print(f"wheel OK: thesis/case2 flown from {sys.argv[1].rsplit('/', 2)[0]} with the model at {r.quad_model()}")
PY
