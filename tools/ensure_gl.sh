#!/usr/bin/env bash
# Headless rendering (mjdmc run --video and its tests) needs Debian's Mesa EGL: checked, and installed when a
# Debian machine lacks it (as root, or with sudo -n). Called by `make test` and `make demo`.
set -euo pipefail
gl_packages="libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0"
command -v dpkg >/dev/null || exit 0
dpkg -s $gl_packages >/dev/null 2>&1 && exit 0
sudo=""
[ "$(id -u)" = 0 ] || sudo="sudo -n"
$sudo apt-get update -qq
$sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $gl_packages
