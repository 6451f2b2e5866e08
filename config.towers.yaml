# Demo of the group ("tower") analysis (Sec. 4.2.2) on planted towers: data/towers holds 9
# synthetic towers of 4 faces each, made by data/towers/make_towers.py from three bundled base
# faces and a fourth for the planted outlier tower T9 (PROVENANCE.md). Six faces, on six
# towers, are replaced by seeded damaged copies with 15 % of the face cut away.
samples: data/towers/samples.tsv
seed: 0
cluster:
  n_clusters: 3
damage:
  samples: [T1N, T2E, T4S, T5W, T7N, T9E]
  fraction: 0.15
  mode: cut
groups:
  n_clusters: 3
