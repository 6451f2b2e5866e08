# For SLURM clusters without accounting (AccountingStorageType=accounting_storage/none, no
# slurmdbd): `sacct` has no record of jobs there, and the plugin's default status check, which
# uses it, never sees a job finish. Ask `squeue` instead (it keeps finished jobs for MinJobAge,
# 300 s by default). Used together with the workflow profile:
#   snakemake --workflow-profile profiles/slurm --profile profiles/slurm-noaccounting
slurm-status-command: squeue
