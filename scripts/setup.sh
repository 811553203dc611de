#!/usr/bin/env bash
# One-time set-up of wrench_act on a fresh machine: a Python >= 3.12 virtual environment in .venv with the
# package (editable) and its test tools, plus FFmpeg's shared libraries so LeRobot decodes videos with torchcodec.
# Re-running is cheap: the venv is rebuilt only when pyproject.toml changes.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${WRENCH_ACT_VENV:-$ROOT/.venv}"
STAMP="$VENV/.wrench_act_setup"

find_python() {
  local candidate
  for candidate in python3.12 python3.13 python3.14 python3; do
    if command -v "$candidate" >/dev/null 2>&1 &&
      "$candidate" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; then
      command -v "$candidate"
      return 0
    fi
  done
  # pyenv machines: the interpreter exists but is not the global default.
  if command -v pyenv >/dev/null 2>&1; then
    for candidate in $(pyenv versions --bare 2>/dev/null | grep -E '^3\.(1[2-9])' | sort -V); do
      if PYENV_VERSION="$candidate" python3 -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; then
        PYENV_VERSION="$candidate" python3 -c 'import sys; print(sys.executable)'
        return 0
      fi
    done
  fi
  return 1
}

ensure_ffmpeg_libs() {
  if ldconfig -p 2>/dev/null | grep -q 'libavutil\.so'; then
    return 0
  fi
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = "0" ]; then
    echo "[setup] installing FFmpeg shared libraries (torchcodec decodes LeRobot videos with them)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -qq --no-install-recommends ffmpeg >/dev/null 2>&1 ||
      { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq --no-install-recommends ffmpeg >/dev/null; }
  else
    echo "[setup] no FFmpeg libraries and no root apt: wrench_act tells LeRobot to decode with PyAV instead" >&2
  fi
}

ensure_ffmpeg_libs

HASH="$(sha256sum "$ROOT/pyproject.toml" | cut -c1-16)"
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$HASH" ] && [ -x "$VENV/bin/python" ]; then
  exit 0
fi

# The venv holds torch's CUDA build from PyPI (~6.1 GiB installed); pip unpacks each wheel beside it first.
REQUIRED_FREE_GIB="${WRENCH_ACT_SETUP_FREE_GIB:-9}"
VENV_PARENT="$(dirname "$VENV")"
mkdir -p "$VENV_PARENT"
if [ -f "$VENV/pyvenv.cfg" ]; then
  rm -rf "$VENV"  # a venv without a matching stamp is stale or half-built; its space counts below
fi
FREE_GIB="$(df -Pk "$VENV_PARENT" | awk 'NR==2 {printf "%d", $4 / 1048576}')"
if [ "$FREE_GIB" -lt "$REQUIRED_FREE_GIB" ]; then
  echo "[setup] only ${FREE_GIB} GiB free under $VENV_PARENT; the venv needs ${REQUIRED_FREE_GIB} GiB." >&2
  echo "[setup] free some disk (old clones' .venv folders, /tmp/pytest-of-*) or set WRENCH_ACT_VENV elsewhere." >&2
  exit 1
fi

PYTHON="$(find_python)" || { echo "[setup] no Python >= 3.12 found (try PYENV_VERSION=3.12.1)" >&2; exit 1; }
echo "[setup] creating $VENV with $PYTHON (LeRobot and torch: ~6 GB, a few minutes; ${FREE_GIB} GiB free)"
"$PYTHON" -m venv "$VENV"
# No pip cache: on a fresh machine it would store every wheel a second time (~3 GB) for no later use.
"$VENV/bin/python" -m pip install -q --no-cache-dir --upgrade pip
"$VENV/bin/python" -m pip install -q --no-cache-dir -e "$ROOT[test]"
echo "$HASH" >"$STAMP"
echo "[setup] done: $VENV"
