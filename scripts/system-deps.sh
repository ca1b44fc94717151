#!/usr/bin/env bash
# Install the system packages skitter needs when they are missing: a C compiler (the kernels
# compiled ahead of time), EGL + Mesa's software renderer for headless rendering, Xvfb +
# xdotool + xwd for the viewer test, the X and GL client libraries bpy links (the Blender
# test) and chromium (the report page's browser test). Only root can install; others get a
# hint.
set -euo pipefail

missing=()
# GL for headless rendering; a virtual X screen, key injection and screen grabs for the
# viewer test.
# bpy links X, Xi, Xrender, Xt, SM, xkbcommon and OpenGL; chromium renders WebGL with its
# own SwiftShader. A C compiler for the kernels built ahead of time (numba's pycc).
for pkg in gcc libc6-dev libegl1 libgl1 libgl1-mesa-dri libosmesa6 libglx-mesa0 xvfb xdotool x11-apps \
  libx11-6 libxext6 libxfixes3 libxi6 libxrender1 libxt6 libsm6 libice6 libxkbcommon0 \
  libopengl0 chromium; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || missing+=("$pkg")
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "skitter: missing system packages for headless rendering: ${missing[*]}" >&2
  echo "skitter: install them as root (apt-get install ${missing[*]}) or rendering will fail" >&2
  exit 0
fi
echo "installing system packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
