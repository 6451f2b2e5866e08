# Local runs: `snakemake --workflow-profile profiles/default` (picked up automatically).
cores: 2
printshellcmds: true
rerun-incomplete: true
keep-going: false
