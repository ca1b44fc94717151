#!/usr/bin/env bash
# Install the system libraries skitter needs when they are missing: EGL + Mesa's software
# renderer for headless MuJoCo rendering. Only root can install; others get a hint.
set -euo pipefail

missing=()
ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || missing+=(libegl1)
ls /usr/lib/*/dri/swrast_dri.so /usr/lib/dri/swrast_dri.so >/dev/null 2>&1 || missing+=(libgl1-mesa-dri)
ldconfig -p 2>/dev/null | grep -q 'libOSMesa.so' || missing+=(libosmesa6)
ldconfig -p 2>/dev/null | grep -q 'libGL.so.1' || missing+=(libgl1)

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
