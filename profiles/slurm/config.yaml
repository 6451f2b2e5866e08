# SLURM runs (README, "Running on a cluster"); the executor plugin: `pip install -e .[slurm]`.
#   snakemake --workflow-profile profiles/slurm
# Partition: the cluster's default (the one `sinfo` marks with *), or
#   --default-resources slurm_partition=NAME   (and slurm_account=NAME where one is required).
# Clusters without accounting (no slurmdbd, so no `sacct`): add
#   --profile profiles/slurm-noaccounting
# Every rule declares its own mem_mb and runtime (rules/common.smk), so nothing here needs
# default resources.
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
retries: 1
# Per-sample rules run in batches: one SLURM job holds the damage + normalize jobs of up to 8
# samples, another the align + match jobs of up to 8, another the export + figure jobs of up to
# 8 (rules/*.smk `group:`). A batch asks for 8 cores and the sum of its jobs' memory.
group-components:
  normalize: 8
  correspond: 8
  export: 8
# Keep .snakemake/slurm_logs after success too (the plugin deletes them otherwise).
slurm-keep-successful-logs: true
# First status check 10 s after a submission, not the plugin's 40 s: most jobs here are short.
slurm-init-seconds-before-status-checks: 10
