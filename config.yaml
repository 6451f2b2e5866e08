# Demo: the 12 bundled homologous 3D composite faces (data/faces), four of them damaged.
# Every key is documented, with its default, in schemas/config.schema.yaml.
samples: data/faces/samples.tsv
seed: 0
template: auto
resolution:
  low: 800
  high: 4000
align:
  estimate_scale: true
match:
  method: cpd
  max_distance: 0.05
restore:
  # From the verification study (results/verify/c_curve.png): masked RPCA restores cut regions
  # best at c >= 2; clustering uses the smoother c = 1 rough restoration (Sec. 3.4.2).
  c: 2.0
  c_rough: 1.0
cluster:
  linkage: average
  n_clusters: 2
  min_cluster_size: 4
damage:
  samples: [f26, f56, m36, m66]
  fraction: 0.15
  mode: cut
