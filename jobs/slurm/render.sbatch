#!/bin/bash
# Renders a job on a Slurm cluster: rank 0 hands out buckets, the other tasks render them.
#
#   sbatch jobs/slurm/render.sbatch                       # jobs/demo.toml
#   sbatch -n 33 jobs/slurm/render.sbatch jobs/demo.toml --spp 256 -o out/demo.png
#
# The arguments are `dispatcher render`'s. Submit it from the repository: the script runs in
# the directory it was submitted from, and relative paths are taken from there. The scene,
# what it includes and the output must be on a file system that every node sees under the
# same path.
#
# Options given to sbatch win over these:
#SBATCH --job-name=dispatcher
#SBATCH --ntasks=3
#SBATCH --overcommit
#SBATCH --output=dispatcher-%j.out
#
# --ntasks is 1 master + the workers: the master mostly waits, hence --overcommit (more tasks
# than CPUs). With --threads 0 (the default) the tasks on a node share its cores.
set -euo pipefail

# The binary: on PATH, or the build tree's; DISPATCHER=... overrides.
dispatcher=${DISPATCHER:-$(command -v dispatcher || echo build/dispatcher/dispatcher)}
(($#)) || set -- jobs/demo.toml

echo "tasks: ${SLURM_NTASKS} on ${SLURM_JOB_NODELIST}"
# srun must give the tasks MPI's world through a PMI plugin: PMIx for Open MPI, pmi2 for
# MPICH (SRUN_MPI=pmi2). A plain srun would start every task as a world of its own, which the
# dispatcher refuses.
srun --mpi="${SRUN_MPI:-pmix}" "$dispatcher" render "$@"
