#!/usr/bin/env bash
# Installs every Debian package the project needs to build, test and plot.
# Idempotent: prints nothing and installs nothing when all are present.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  liblcm-dev liblcm-bin
  libopenmpi-dev openmpi-bin
  libeigen3-dev libsuitesparse-dev libnlopt-cxx-dev libhdf5-dev libfftw3-dev
  libgmsh-dev gmsh
  calculix-ccx
  petsc-dev libssl-dev
  libtomlplusplus-dev libnanoflann-dev libmuparser-dev
  libopenblas0-pthread liblapack-dev
  libgtest-dev libgmock-dev
  iproute2 util-linux procps
  python3 python3-numpy python3-scipy python3-matplotlib python3-h5py
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}" >&2
sudo_cmd=()
[ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
