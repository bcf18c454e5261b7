# Snakemake profile for a SLURM cluster: `snakemake --profile config/slurm`.
# Needs the executor plugin: pip install -e '.[cluster]' (snakemake-executor-plugin-slurm).
# The rules are the same as on one machine; only where the jobs run changes.
# tests/test_slurm.py runs the pipeline through this file on a one-node cluster.
executor: slurm
jobs: 200                     # sweep points submitted at once
latency-wait: 60              # shared filesystems can be slow to show new files
retries: 1
printshellcmds: true
# The plugin asks sacct for job states when sacct is installed, and sacct fails on a cluster
# without accounting storage (the workflow then waits for ever).  squeue needs none; it only
# sees a finished job for MinJobAge (SLURM's default 300 s is enough), and the plugin turns
# to sacct by itself where MinJobAge is too short for squeue.
slurm-status-command: squeue
default-resources:
  mem_mb: 4000
  runtime: 60                 # minutes
  # slurm_account: my_account # set these for your site
  # slurm_partition: compute
set-resources:
  stability_report:
    runtime: 30
