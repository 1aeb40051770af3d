#!/bin/sh
# Installs every Debian package the project needs; does nothing when all are present.
# usage: tools/install-deps.sh [--bench]   (--bench adds the OpenMP OpenBLAS the PyTorch peers of
# bench/ run fastest with; the tests never need it)
set -eu

# Keep this list complete: a fresh Debian 12 machine needs nothing else to build and test.
# clang and libclang-rt-14-dev (libFuzzer's runtime, only a recommendation of clang) are for the
# fuzz build (TP_FUZZ=ON, docs/testing.md). slurmctld, slurmd, slurm-client and munge are for the
# Slurm test of `taskphase sweep`, which starts its own daemons from a temporary configuration
# (the packages' system services are not used). libopenmpi-dev and openmpi-bin are for MPI
# data-parallel training (TP_MPI, parallel/) and its tests under mpirun; without them it is not built.
# pybind11-dev, python3-dev, python3-numpy and python3-pandas are for the Python package (python/)
# and its tests; python3-torch for examples/cleanrl_ppo.py, which a fast test runs; libdnnl-dev
# (oneDNN) for bench/bf16_gemm; zlib1g-dev to read numpy's compressed .npz demonstrations.
PACKAGES="build-essential cmake pkg-config git clang-format
libeigen3-dev libbox2d-dev libbullet-dev liblua5.4-dev libsqlite3-dev sqlite3 libedit-dev
libgtest-dev libcairo2-dev gnuplot-nox libopenblas0-pthread
clang libclang-rt-14-dev
slurmctld slurmd slurm-client munge
libopenmpi-dev openmpi-bin
pybind11-dev python3-dev python3-numpy python3-pandas python3-torch
libdnnl-dev zlib1g-dev"
if [ "${1:-}" = "--bench" ]; then
  PACKAGES="$PACKAGES libopenblas0-openmp"
elif [ $# -gt 0 ]; then
  echo "install-deps: unknown option $1 (known: --bench)" >&2
  exit 2
fi

missing=""
for p in $PACKAGES; do
  # dpkg-query prints "install ok installed" only for a fully installed package.
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $p"
  fi
done

if [ -z "$missing" ]; then
  echo "install-deps: all packages present"
  exit 0
fi

echo "install-deps: installing$missing"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    SUDO="sudo"
  else
    echo "install-deps: need root (or sudo) to install:$missing" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
# shellcheck disable=SC2086
$SUDO apt-get install -y --no-install-recommends $missing
