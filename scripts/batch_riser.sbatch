#!/usr/bin/env bash
# Cluster batch job: the coupled riser with the gas decomposed over MPI ranks
# and the particle engine attached to it through shared memory on the node of
# the master rank.
#
#   sbatch scripts/batch_riser.sbatch [CASE]      (Slurm)
#   bash   scripts/batch_riser.sbatch [CASE]      (a workstation: same steps)
#
# CASE defaults to foam_case. The gas runs on SLURM_NTASKS ranks (2 without
# Slurm), the engine on CYLFLOW_THREADS threads. For an engine on another
# node than the master rank, set `transport file;` in
# constant/couplingProperties (a shared file system; see openfoam/EXCHANGE.md).
#SBATCH --job-name=cylflow-riser
#SBATCH --nodes=1
#SBATCH --ntasks=4
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=cylflow-riser-%j.log
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -n "${SLURM_SUBMIT_DIR:-}" ]; then ROOT=$(cd "$SLURM_SUBMIT_DIR" && pwd); fi
CASE=$(cd "${1:-$ROOT/foam_case}" && pwd)
RANKS=${SLURM_NTASKS:-2}
THREADS=${CYLFLOW_THREADS:-2}

"$ROOT/scripts/setup"
. "$ROOT/scripts/foam-env"
(cd "$ROOT" && cargo build --release --quiet --bin cylflow)
CYLFLOW="$ROOT/target/release/cylflow"

# The solver's environment as the engine would give it (glibc malloc
# settings that keep OpenFOAM's per-step temporaries from faulting in again).
eval "$("$CYLFLOW" solver-env)"

# One channel per job, so that jobs sharing a node do not meet.
export CYLFLOW_CHANNEL="cylflow-${SLURM_JOB_ID:-$$}"

cd "$CASE"
blockMesh > log.blockMesh 2>&1
# Axial slabs: the riser is tall and thin, so this gives the smallest interfaces.
foamDictionary -entry numberOfSubdomains -set "$RANKS" system/decomposeParDict > /dev/null
foamDictionary -entry coeffs.n -set "(1 1 $RANKS)" system/decomposeParDict > /dev/null
decomposePar -force > log.decomposePar 2>&1
"$CYLFLOW" check "$CASE" > log.cylflow-check

if command -v srun > /dev/null && [ -n "${SLURM_JOB_ID:-}" ]; then
    srun --ntasks="$RANKS" cylflowFoam -parallel > log.cylflowFoam 2>&1 &
else
    mpirun -np "$RANKS" --oversubscribe --mca mpi_yield_when_idle 1 \
        cylflowFoam -parallel > log.cylflowFoam 2>&1 &
fi
solver=$!

# The engine attaches to the solver the job started; if either side fails,
# the other stops (the exchange's liveness checks), and so does the job.
status=0
"$CYLFLOW" run "$CASE" --attach --no-progress --threads "$THREADS" || status=$?
wait "$solver" || status=$?
if [ "$status" -ne 0 ]; then
    echo "batch: failed (status $status); see $CASE/log.cylflowFoam" >&2
    exit "$status"
fi
reconstructPar > log.reconstructPar 2>&1
echo "batch: done; results in $CASE (particles in $CASE/particles/cylinders.pvd)"
