#!/bin/bash
# One granwave case driven by LAMMPS over a cluster's MPI ranks (dem.engine = "lammps";
# docs/scale.md). Submit with: sbatch examples/slurm_lammps_engine.sh CASE.toml OUT
# The packing is prepared (or taken from the cache) first, on one node, by granwave's own
# engine; then every rank of the allocation runs LAMMPS' share of the strip.
#SBATCH --job-name=granwave-lammps
#SBATCH --ntasks=64
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --output=granwave-lammps-%j.log
set -euo pipefail
case_file=$1
out=$2
# The packing, once (a requeued job keeps it; an interrupted preparation continues).
if [ ! -s "$out/packing/packing.gwp" ]; then
  prep_resume=()
  [ -e "$out/packing/prepare.checkpoint" ] && prep_resume=(--resume)
  granwave prepare "$case_file" --out "$out/packing" --threads "${SLURM_CPUS_ON_NODE:-1}" "${prep_resume[@]}"
fi
# The driven run on every rank; resumable from its last checkpoint if the job is requeued.
resume=()
[ -e "$out/dem/lammps/checkpoint.json" ] && resume=(--resume)
srun granwave dem "$case_file" --out "$out/dem" --packing "$out/packing/packing.gwp" --engine lammps --threads 1 "${resume[@]}"
# Analysis and fit on one rank.
granwave analyse "$out/dem/fields.nc" --out "$out/analysis"
granwave fit "$out/analysis/profile_E.csv" --out "$out/fit"
