#!/usr/bin/env bash
# Idempotent set-up: system libraries, then a virtual environment in .venv with the pinned stack.
# A stamp of the requirements' hash skips the pip step when nothing changed.
set -euo pipefail
cd "$(dirname "$0")/.."

apt_pkgs=(libusb-1.0-0 libgomp1 chromium)  # chromium: the report page's browser test (psag/report/browser.py)
missing=()
for p in "${apt_pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing system packages: ${missing[*]}"
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq
  # debconf's "delaying package configuration, since apt-utils is not installed" is harmless here
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" 2>&1 >/dev/null \
    | { grep -v "^debconf: delaying package configuration" || true; } >&2
fi

PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
[ -x .venv/bin/python ] || "$PY" -m venv .venv

stamp=.venv/.psag-stamp
want=$(cat requirements.txt pyproject.toml | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup: installing Python packages into .venv (first time takes a few minutes)"
  # (the filter drops pip's notes about local index folders this machine does not have)
  quiet() { "$@" 2>&1 | { grep -v "is ignored: it is neither a file nor a directory" || true; }; return "${PIPESTATUS[0]}"; }
  quiet .venv/bin/pip install -q --upgrade pip
  quiet .venv/bin/pip install -q -r requirements.txt
  # PYTHONWARNINGS: setuptools' "Editable installation" banner (a BuildBackendWarning about
  # same-named folders, which this layout does not have) says nothing a user can act on
  PYTHONWARNINGS=ignore quiet .venv/bin/pip install -q --no-deps -e .
  echo "$want" > "$stamp"
fi
