# SLURM runs (needs `pip install snakemake-executor-plugin-slurm`):
#   snakemake --workflow-profile profiles/slurm --sdm conda
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
default-resources:
  slurm_partition: "main"
  mem_mb: 4000
  runtime: 30
