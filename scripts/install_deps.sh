#!/usr/bin/env bash
# Installs the Debian 12 packages granmps builds with (and, with --with-movie, ffmpeg for the
# movies of `granmps render`). Idempotent: runs apt-get only when a package is missing, and
# apt-get update only then.
set -euo pipefail
packages=(build-essential cmake ninja-build pkg-config libeigen3-dev libtomlplusplus-dev
          libcli11-dev libfmt-dev nlohmann-json3-dev libcairo2-dev libgtest-dev
          libbenchmark-dev libhypre-dev openmpi-bin libtrilinos-zoltan-dev python3-matplotlib python3-numpy
          python3-dev pybind11-dev python3-pytest python3-pandas
          clang libclang-rt-14-dev)
[ "${1:-}" = "--with-movie" ] && packages+=(ffmpeg)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "granmps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
