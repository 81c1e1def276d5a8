#!/usr/bin/env bash
# Installs the Debian packages that off-screen rendering needs (Mesa's EGL), if any is missing.
set -euo pipefail
pkgs="libegl1 libegl-mesa0 libgl1-mesa-dri"
missing=""
for p in $pkgs; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if ! command -v apt-get >/dev/null 2>&1; then
  echo "missing EGL packages:$missing (install them with your package manager)" >&2
  exit 0
fi
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
echo "installing the Debian packages$missing (apt-get)" >&2
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq $missing >/dev/null
