#!/usr/bin/env bash
# Installs every build and run-time dependency of vvc from Debian packages
# (Debian 12 "bookworm"). Idempotent: does nothing when all are present.
# Keep this list in lockstep with the Dockerfile.
set -euo pipefail

PACKAGES=(
  cmake g++ ninja-build pkg-config git
  libeigen3-dev libsuitesparse-dev coinor-libipopt-dev libtorch-dev
  libcli11-dev libyaml-cpp-dev libdnnl-dev
  libgtest-dev libgmock-dev libbenchmark-dev libopenblas-dev
  libopenmpi-dev openmpi-bin libprotobuf-dev protobuf-compiler
  python3 python3-numpy python3-matplotlib python3-yaml
  python3-dev pybind11-dev python3-pytest python3-torch
  clang libclang-rt-14-dev clang-format
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} Debian packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq "${missing[@]}" >/tmp/vvc-setup-apt.log 2>&1 || { tail -30 /tmp/vvc-setup-apt.log; exit 1; }
echo "setup: done (log in /tmp/vvc-setup-apt.log)"
