#!/bin/bash
# Example Slurm job for a long jetsph run as a requeue chain (issue 18, item 6; docs/mpi.md,
# "Batch systems"). Each time the job starts it runs one link, tools/jetsph_chain: the run
# from the scene the first time, a resume from the newest checkpoint after that. Ten minutes
# before the wall-time limit Slurm sends SIGUSR1 to every task; jetsph checkpoints after the
# step it is in and exits with code 3, and the job requeues itself. Exit 0: the run reached
# its t_end. Any other code stops the chain (README, "Exit codes").
#
#   sbatch --export=ALL,SCENE=configs/diesel_3d.toml,OUT=$SCRATCH/diesel_3d tools/slurm_jetsph.sbatch
#
# Adjust nodes, tasks and time to the machine. Choose the lead time (USR1@600) longer than the
# slowest step plus one checkpoint write (the run prints both: "checkpoint: ... (… MB, … ms)").
#SBATCH --job-name=jetsph
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=16
#SBATCH --cpus-per-task=1
#SBATCH --time=12:00:00
#SBATCH --signal=USR1@600
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=jetsph-%j.log
set -u
cd "${SLURM_SUBMIT_DIR:-.}"
SCENE=${SCENE:-configs/diesel_3d.toml}
OUT=${OUT:-runs/$(basename "$SCENE" .toml)}
# one MPI rank per task, one thread each (the binary built with --features mpi)
export LAUNCH=${LAUNCH:-srun}
echo "$(date -Is) job $SLURM_JOB_ID (restart ${SLURM_RESTART_COUNT:-0}): $SCENE -> $OUT"
tools/jetsph_chain "$OUT" "$SCENE" --threads 1 --quiet
code=$?
case $code in
    0) echo "$(date -Is) done: $OUT/summary.json" ;;
    3) echo "$(date -Is) checkpointed before the limit: requeue"
       scontrol requeue "$SLURM_JOB_ID" ;;
    *) echo "$(date -Is) jetsph failed with exit code $code: chain stopped"
       exit "$code" ;;
esac
