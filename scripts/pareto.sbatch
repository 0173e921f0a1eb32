#!/usr/bin/env bash
# Cluster batch job: the sweeps of scripts/pareto as a Slurm job array, one
# array task per point (each a case directory made with foamDictionary
# -set), and a job that collects them into the same pareto.csv and plot
# once all have finished.
#
#   bash scripts/pareto.sbatch submit SCENE [OUT] [-- PARETO OPTIONS]
#       prepares the scene's cases in OUT (default target/pareto), then
#       submits the array (one task per point) and the collecting job,
#       which runs only if every task succeeded (afterok);
#   sbatch --array=0-N scripts/pareto.sbatch SCENE [OUT]
#       what `submit` submits: task SLURM_ARRAY_TASK_ID runs that point;
#   sbatch --dependency=afterok:JOB scripts/pareto.sbatch SCENE [OUT]
#       without an array task: collects.
#
# SCENE is riser, bed, packed or settle. PARETO OPTIONS go to the preparation (e.g. --end 0.2
# for a quick sweep). Each task runs its point on CYLFLOW_THREADS engine
# threads (default: the task's cpus-per-task), so that its wall time is that
# of a point with the node's cores to itself; the gas solver alternates with
# the engine on the same cores. Without Slurm, `scripts/pareto --jobs N` runs
# the same tasks on one machine.
#SBATCH --job-name=cylflow-pareto
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=cylflow-pareto-%A_%a.log
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -n "${SLURM_SUBMIT_DIR:-}" ] && [ -x "$SLURM_SUBMIT_DIR/scripts/pareto" ]; then
    ROOT=$(cd "$SLURM_SUBMIT_DIR" && pwd)
fi
PARETO=$ROOT/scripts/pareto

usage() {
    sed -n 2,21p "${BASH_SOURCE[0]}" >&2
    exit 2
}

if [ "${1:-}" = submit ]; then
    shift
    scene=${1:?$(usage)}
    shift
    out=$ROOT/target/pareto
    if [ $# -gt 0 ] && [ "$1" != -- ]; then out=$1; shift; fi
    [ "${1:-}" != -- ] || shift
    command -v sbatch > /dev/null || {
        echo "pareto.sbatch: sbatch not found (no Slurm here); run scripts/pareto --scene $scene --jobs N instead" >&2
        exit 1
    }
    out=$(mkdir -p "$out" && cd "$out" && pwd)
    n=$("$PARETO" --scene "$scene" --out "$out" "$@" --prepare)
    array=$(sbatch --parsable --array=0-$((n - 1)) "${BASH_SOURCE[0]}" "$scene" "$out")
    collector=$(sbatch --parsable --dependency=afterok:"$array" "${BASH_SOURCE[0]}" "$scene" "$out")
    echo "pareto.sbatch: $scene: $n points in array job $array, collected by job $collector into $out/$scene"
    exit 0
fi

scene=${1:?$(usage)}
out=${2:-$ROOT/target/pareto}
threads=${CYLFLOW_THREADS:-${SLURM_CPUS_PER_TASK:-2}}
if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
    exec "$PARETO" --scene "$scene" --out "$out" --threads "$threads" --task "$SLURM_ARRAY_TASK_ID"
else
    exec "$PARETO" --scene "$scene" --out "$out" --collect
fi
