#!/usr/bin/env bash
# One-step set-up for a fresh Debian machine, then run the main job or the tests.
#   ./bootstrap.sh demo   set up, then open the editor on the bundled demo utterance
#   ./bootstrap.sh test   set up, then run the whole test suite (extra args go to pytest)
set -euo pipefail
cd "$(dirname "$0")"

DEBIAN_PACKAGES=(
  # the virtual environment itself
  python3-venv
  # Qt offscreen
  libglib2.0-0 libegl1 libgl1 libx11-6 libdbus-1-3 libfontconfig1 libfreetype6 libxkbcommon0
  # QtMultimedia
  libpulse0 libva2 libva-drm2 libxext6 libxrandr2 libdrm2
  # a real X window under Xvfb
  xvfb xauth libx11-xcb1 libxcb1 libxcb-cursor0 libxcb-icccm4 libxcb-image0 libxcb-keysyms1
  libxcb-randr0 libxcb-render0 libxcb-render-util0 libxcb-shape0 libxcb-shm0 libxcb-sync1
  libxcb-util1 libxcb-xfixes0 libxcb-xkb1 libxkbcommon-x11-0 libxcb-glx0
  # audio path for tests (null sink) and test speech
  pulseaudio pulseaudio-utils espeak-ng sox
)

# only the test suite needs these: real Blender for the keys-json importer test
TEST_DEBIAN_PACKAGES=(blender)

install_debian_packages() {
  command -v dpkg-query >/dev/null || return 0
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -eq 0 ]; then
    echo "bootstrap: installing Debian packages: ${missing[*]}" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  else
    echo "bootstrap: missing Debian packages; run as root:" >&2
    echo "  sudo apt-get install ${missing[*]}" >&2
  fi
}

setup_venv() {
  local stamp=.venv/.installed
  if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
  fi
  if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -e ".[test,bench]"
    touch "$stamp"
  fi
}

cmd=${1:-demo}
shift || true
if [ "$cmd" = test ]; then
  install_debian_packages "${DEBIAN_PACKAGES[@]}" "${TEST_DEBIAN_PACKAGES[@]}"
else
  install_debian_packages "${DEBIAN_PACKAGES[@]}"
fi
setup_venv
case "$cmd" in
  demo)
    # the editor on the bundled demo utterance (or on FILE: ./bootstrap.sh demo FILE)
    if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ]; then
      echo "bootstrap: no display; starting the editor on a virtual screen (xvfb-run)" >&2
      exec xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/viseme-editor "$@"
    fi
    exec .venv/bin/viseme-editor "$@"
    ;;
  test)
    export QT_QPA_PLATFORM=${QT_QPA_PLATFORM:-offscreen}
    exec .venv/bin/python -m pytest "$@"
    ;;
  *)
    echo "usage: ./bootstrap.sh demo|test [args]" >&2
    exit 2
    ;;
esac
