#!/usr/bin/env bash
# scripts/setup.sh - make this checkout ready to run: install missing Debian
# packages, fetch the scanned meshes (assets/fetch.sh), configure and build.
# Quick (well under a second plus the no-op build) when everything is present.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

PKGS=(cmake g++ make pocl-opencl-icd ocl-icd-opencl-dev opencl-clhpp-headers
      libstb-dev libtinyobjloader-dev libtinygltf-dev doctest-dev nlohmann-json3-dev libcli11-dev
      assimp-utils gltfpack libembree-dev clang-14 llvm-14 clang-15 libclang-rt-14-dev clinfo python3-matplotlib python3-yaml
      oclgrind)
# the Python module (python/): pybind11 and the headers to build it, NumPy and pytest to test it
PKGS+=(pybind11-dev python3-dev python3-numpy python3-pytest)
# the wheel (pyproject.toml, setup.py): PEP 517's build front end and setuptools' wheel
# backend, and the venv the wheel test installs it into (tests/check_wheel.sh)
PKGS+=(python3-build python3-setuptools python3-wheel python3-venv)
# a second OpenCL implementation for the device suites: Mesa's rusticl (its llvmpipe CPU device,
# with RUSTICL_ENABLE=llvmpipe), whose OpenCL C goes through SPIR-V and NIR instead of PoCL's path
PKGS+=(mesa-opencl-icd libclc-15)
# the Slurm recipe run on a one-node cluster of this machine (tests/check_slurm.sh)
PKGS+=(slurm-wlm munge)
# clrt view (GLFW and OpenGL), and its tests: a virtual X server and real X input events
PKGS+=(libglfw3-dev libgl-dev xvfb xauth xdotool)
# the .clrt checksum (xxHash)
PKGS+=(libxxhash-dev)

# ---- 1. Debian packages ------------------------------------------------------
if command -v dpkg-query >/dev/null 2>&1; then
  # one dpkg-query for all; a package it does not know is simply not listed
  installed="$(dpkg-query -W -f='${Package} ${Status}\n' "${PKGS[@]}" 2>/dev/null \
               | awk '/install ok installed$/ {print $1}' || true)"
  missing=()
  for p in "${PKGS[@]}"; do
    grep -qxF "$p" <<<"$installed" || missing+=("$p")
  done
  # node + npm may come from outside apt: only the command matters
  command -v npm >/dev/null 2>&1 || missing+=(npm)

  if [ "${#missing[@]}" -gt 0 ]; then
    echo "setup: installing ${missing[*]}"
    SUDO=()
    if [ "$(id -u)" != 0 ]; then
      if command -v sudo >/dev/null 2>&1; then SUDO=(sudo); else SUDO=(none); fi
    fi
    if [ "${SUDO[*]}" = none ]; then
      echo "setup: WARNING: not root and no sudo; cannot install: ${missing[*]}" >&2
    else
      "${SUDO[@]}" apt-get update -qq
      "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y -qq --no-install-recommends "${missing[@]}"
    fi
  else
    echo "setup: all ${#PKGS[@]} Debian packages present (and npm)"
  fi
else
  echo "setup: WARNING: no dpkg-query (not Debian?); install these yourself: ${PKGS[*]} npm" >&2
fi

# ---- 2. scanned meshes -------------------------------------------------------
assets/fetch.sh

# ---- 3. configure + build ----------------------------------------------------
if [ ! -f CMakeLists.txt ]; then
  echo "setup: ERROR: no CMakeLists.txt in $(pwd)" >&2
  exit 1
fi
# a cache made for another source tree (moved/copied checkout) cannot be reused
if [ -f build/CMakeCache.txt ] && \
   ! grep -qxF "CMAKE_HOME_DIRECTORY:INTERNAL=$(pwd -P)" build/CMakeCache.txt; then
  echo "setup: build/ was configured for another source tree; reconfiguring"
  rm -rf build
fi
if [ ! -f build/CMakeCache.txt ]; then
  echo "setup: configuring build/ (Release)"
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
fi
echo "setup: building build/"
cmake --build build -j2
