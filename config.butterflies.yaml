# Demo: the 20 MPEG-7 butterfly silhouettes (data/butterflies), four of them damaged.
# Run: snakemake --configfile config.butterflies.yaml --directory results-butterflies
samples: data/butterflies/samples.tsv
seed: 0
template: auto
resolution:
  low: 100
  # 1,000 points keep the outline within 0.2 px of a 2,000 px contour (400 points: 0.3-0.4 px).
  high: 1000
align:
  estimate_scale: true
match:
  # A soft CPD covers the species' differences (antennae, legs, wing outlines); with the 2D cut
  # leaving a gap in the outline, the lost arc still has no partner. `method: contour` finds the
  # loss better (benchmarks/RESULTS_correspondence_2d.md) but marks more of the natural
  # differences as missing too, which here restores worse (README, butterflies demo).
  method: cpd
  max_distance: 0.05
  beta: 0.5
  lam: 0.5
restore:
  # From the verification study on this group (results/verify/c_curve.tsv, the four demo
  # samples left out): the masked-RPCA error of cut copies falls with c up to a plateau at
  # c = 5 (0.0059 at c = 1, 0.00042 at 2, 0.00012 at 3, 0.00011 at 5 and 8 RMS radii). Several
  # species make a group far from low-rank, so each sample keeps more of its own shape than
  # the faces (c = 2). Clustering uses the smoother c = 1 rough restoration (Sec. 3.4.2).
  c: 5.0
  c_rough: 1.0
cluster:
  linkage: average
  n_clusters: 3
  min_cluster_size: 4
damage:
  samples: [butterfly-3, butterfly-8, butterfly-13, butterfly-18]
  fraction: 0.12
  mode: cut
