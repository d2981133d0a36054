#!/usr/bin/env bash
# Installs every Debian 12 package granwave needs to build, test, benchmark and plot.
# Idempotent; run as root (or through sudo). No other network access is needed, ever.
#   scripts/install-deps.sh            build, test, run, plot (Google Benchmark included)
#   scripts/install-deps.sh --bench    also what bench/ compares and profiles with: LAMMPS
#                                      (bench/dem_vs_lammps.sh, the `lammps` test label), MPI
#                                      for its two ranks, perf and valgrind, and SciPy
#                                      (bench/fit_weighting_mc.py)
set -euo pipefail
packages=(
  build-essential cmake pkg-config git
  libeigen3-dev libsundials-dev libfftw3-dev petsc-dev
  libgtest-dev libbenchmark-dev
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libfmt-dev libnetcdf-dev netcdf-bin zlib1g-dev
  liblammps-dev  # the LAMMPS engine (dem.engine = "lammps"; its test engine.lammps)
  python3-matplotlib python3-numpy python3-netcdf4
  help2man  # the man page, made from the help text at build time
  python3-xarray python3-pint udunits-bin python3-pandas  # the outputs read as other tools read them (tests)
  python3-vtk9 python3-meshio
  slurm-wlm munge  # the job-array test (tests/slurm_test.sh) starts its own daemons
)
for arg in "$@"; do
  case $arg in
    --bench) packages+=(lammps openmpi-bin linux-perf valgrind python3-scipy) ;;
    *) echo "scripts/install-deps.sh: unknown option '$arg' (the one option is --bench)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi
