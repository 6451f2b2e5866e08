# Demo: the 20 MPEG-7 butterfly silhouettes (data/butterflies), four of them damaged.
# Run: snakemake --configfile config.butterflies.yaml --directory results-butterflies
samples: data/butterflies/samples.tsv
seed: 0
template: auto
resolution:
  low: 100
  high: 400
align:
  estimate_scale: true
match:
  method: cpd
  max_distance: 0.05
  beta: 0.5
  lam: 0.5
restore:
  # From the verification study (results/verify/c_curve.png): masked RPCA restores cut regions
  # best at c >= 2; clustering uses the smoother c = 1 rough restoration (Sec. 3.4.2).
  c: 2.0
  c_rough: 1.0
cluster:
  linkage: average
  n_clusters: 3
  min_cluster_size: 4
damage:
  samples: [butterfly-3, butterfly-8, butterfly-13, butterfly-18]
  fraction: 0.12
  mode: cut
