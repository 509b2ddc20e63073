#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs the Debian 12 packages dctcal needs, only those that are missing.
# Run as root (or with sudo). See README.md "Dependencies" for why each is there.
set -euo pipefail
packages=(build-essential cmake pkg-config libsundials-dev libcyaml-dev libyaml-dev gnuplot-nox
          libnlopt-dev coinor-libipopt-dev libsqlite3-dev libjansson-dev nettle-dev libxml2-dev
          libxml2-utils libopenmpi-dev openmpi-bin)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
