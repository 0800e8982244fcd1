#!/usr/bin/env bash
# One script behind the README's two commands.
#   bash .ci/setup.sh run    set everything up, then run the main job on the built-in example
#   bash .ci/setup.sh test   set everything up, then run the whole test suite
# It installs what is missing: Debian packages (Xvfb and the libraries Qt's xcb platform and
# VTK need), a virtual environment in .venv, and the project with its test extras.
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-test}"

debs=(xvfb xauth libxcb-cursor0 libxkbcommon-x11-0 libxkbcommon0 libxcb-icccm4 libxcb-keysyms1
      libxcb-shape0 libxcb-xinerama0 libxcb-image0 libxcb-render-util0 libxcb-randr0
      libxcb-xfixes0 libxcb-sync1 libxcb-xkb1 libegl1 libgl1 libxrender1 libfontconfig1
      libdbus-1-3 libglib2.0-0)
python3 -c 'import ensurepip' 2>/dev/null || debs+=(python3-venv)
missing=()
for p in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "planarlines setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
stamp=.venv/.planarlines-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "planarlines setup: installing the Python packages into .venv (log: .venv/pip-install.log)"
  if ! { .venv/bin/python -m pip install --upgrade pip && .venv/bin/python -m pip install -e '.[test]'; } \
        > .venv/pip-install.log 2>&1; then
    tail -n 30 .venv/pip-install.log >&2
    echo "planarlines setup: pip install failed (full log: .venv/pip-install.log)" >&2
    exit 1
  fi
  touch "$stamp"
fi

case "$mode" in
  run)
    if [ -n "${DISPLAY:-}" ] || [ -n "${WAYLAND_DISPLAY:-}" ]; then
      exec .venv/bin/planarlines gui
    fi
    out="planarlines-example"
    echo "planarlines setup: no display; running the headless pipeline on the built-in example into $out/"
    exec .venv/bin/planarlines example --out "$out"
    ;;
  test)
    .venv/bin/ruff format --check app solver widgets tests resources
    .venv/bin/ruff check app solver widgets tests resources
    .venv/bin/lint-imports
    .venv/bin/mypy
    exec xvfb-run -a -s "-screen 0 1920x1200x24" .venv/bin/python -m pytest "${@:2}"
    ;;
  *)
    echo "usage: bash .ci/setup.sh run|test" >&2; exit 2 ;;
esac
