#!/usr/bin/env bash
# Installs the Debian 12 packages Glint builds and tests with. Safe to run twice:
# apt-get only installs what is missing. Needs root (or sudo).
set -euo pipefail
packages=(build-essential cmake pkg-config
  libopencv-dev libopencv-contrib-dev libopenmesh-dev libglm-dev nlohmann-json3-dev
  libgtest-dev libeigen3-dev libepoxy-dev libegl-dev libegl-mesa0 libgl1-mesa-dri
  libcpp-httplib-dev libceres-dev zlib1g-dev
  libaravis-dev aravis-tools aravis-tools-cli libusb-1.0-0-dev
  libssl-dev curl)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
