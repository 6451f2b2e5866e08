# Demo: the 20 MPEG-7 butterfly silhouettes (data/butterflies), four of them damaged.
# Run: snakemake --configfile config.butterflies.yaml --directory results-butterflies
# Every other key takes its default (schemas/config.schema.yaml), as on a user's first run.
samples: data/butterflies/samples.tsv
seed: 0
cluster:
  n_clusters: 3
damage:
  samples: [butterfly-3, butterfly-8, butterfly-13, butterfly-18]
  fraction: 0.12
  mode: cut
