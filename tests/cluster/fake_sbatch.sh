#!/usr/bin/env bash
# Stands in for sbatch in the cluster test: Snakemake's cluster-generic executor
# calls it with a job script; it records the submission, starts the script in
# the background (as a scheduler would, later and elsewhere) and prints a job id.
set -euo pipefail
jobscript="${@: -1}"
record="${FAKE_SBATCH_RECORD:?set FAKE_SBATCH_RECORD to a file}"
rule=$(grep -o "\"rule\": *\"[A-Za-z0-9_]*\"" "$jobscript" | head -n 1 | sed "s/.*: *\"\\(.*\\)\"/\\1/" || true)
echo "submitted ${rule:-unknown} $*" >> "$record"
nohup bash "$jobscript" > "${jobscript}.out" 2>&1 &
echo "$!"
