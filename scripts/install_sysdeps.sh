#!/usr/bin/env bash
# System packages mocon needs beyond its Python wheels (Debian/Ubuntu), installed once.
#
#   libegl1 libgl1-mesa-dri  software OpenGL (Mesa llvmpipe) behind EGL: MuJoCo's offscreen
#                            renderer for the rendered video (MUJOCO_GL=egl)
#   libosmesa6               the OSMesa fallback (MUJOCO_GL=osmesa)
#   chromium                 headless browser that the report test opens the HTML report in
#
# Extra package names given as arguments are installed too (make test adds opencv-doc: the sample
# images and video the detector tests read).
#
# Idempotent: packages already installed are skipped, and nothing runs when all are there. It calls
# apt-get only as root; otherwise it names what is missing and exits non-zero (set
# MOCON_SYSDEPS_OPTIONAL=1 to only warn). MP4 encoding needs no system package (PyAV ships FFmpeg).
set -euo pipefail

PACKAGES=(libegl1 libgl1-mesa-dri libosmesa6 chromium "$@")

missing=()
for pkg in "${PACKAGES[@]}"; do
    status=$(dpkg-query -W -f='${db:Status-Status}' "$pkg" 2>/dev/null || true)
    if [ "$status" != "installed" ]; then
        missing+=("$pkg")
    fi
done

if [ "${#missing[@]}" -eq 0 ]; then
    exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "install_sysdeps: no apt-get here; install these packages by hand: ${missing[*]}" >&2
    [ "${MOCON_SYSDEPS_OPTIONAL:-0}" = "1" ] && exit 0
    exit 1
fi

if [ "$(id -u)" -ne 0 ]; then
    echo "install_sysdeps: missing system packages: ${missing[*]}" >&2
    echo "install_sysdeps: run as root, or: sudo apt-get install -y ${missing[*]}" >&2
    [ "${MOCON_SYSDEPS_OPTIONAL:-0}" = "1" ] && exit 0
    exit 1
fi

echo "install_sysdeps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq "${missing[@]}"
