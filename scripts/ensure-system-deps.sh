#!/usr/bin/env bash
# Installs the Debian packages rimless uses outside Python, when they are missing:
#   render  - OSMesa / EGL, for MuJoCo's offscreen renderer (`rimless simulate --video`)
#   browser - Chromium, for the tests that open the HTML report in a real browser
# Needs root (or sudo) and apt-get; does nothing for what is already installed.
set -euo pipefail
want=()
for what in "$@"; do
  case "$what" in
    render)  dpkg -s libosmesa6 >/dev/null 2>&1 || want+=(libosmesa6)
             dpkg -s libegl1 >/dev/null 2>&1 || want+=(libegl1)
             dpkg -s libgl1 >/dev/null 2>&1 || want+=(libgl1) ;;
    browser) command -v chromium >/dev/null 2>&1 || want+=(chromium) ;;
    *) echo "ensure-system-deps: unknown group '$what'" >&2; exit 2 ;;
  esac
done
[ ${#want[@]} -eq 0 ] && exit 0
if ! command -v apt-get >/dev/null 2>&1; then
  echo "ensure-system-deps: please install ${want[*]} (no apt-get here)" >&2; exit 1
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "ensure-system-deps: installing ${want[*]}" >&2
$SUDO apt-get update -qq >/dev/null
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${want[@]}" >/dev/null
