# Snakemake profile for a SLURM cluster: `snakemake --profile config/slurm`.
# Needs the executor plugin: pip install -e '.[cluster]' (snakemake-executor-plugin-slurm).
# The rules are the same as on one machine; only where the jobs run changes.
executor: slurm
jobs: 200                     # sweep points submitted at once
latency-wait: 60              # shared filesystems can be slow to show new files
retries: 1
printshellcmds: true
default-resources:
  mem_mb: 4000
  runtime: 60                 # minutes
  # slurm_account: my_account # set these for your site
  # slurm_partition: compute
set-resources:
  stability_report:
    runtime: 30
