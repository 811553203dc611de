#!/usr/bin/env bash
# The main job on the twin: set up (if needed), generate demonstrations, train wrench_act, evaluate it with
# lerobot-eval at 50 Hz and print the success rate. Extra arguments go to wrench-act-demo (see --help).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 HF_DATASETS_OFFLINE=1
exec "${WRENCH_ACT_VENV:-$ROOT/.venv}/bin/wrench-act-demo" "$@"
