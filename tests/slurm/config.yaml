# The SLURM test's workflow (.ci/slurm_test.sh): the smallest run that still has every kind of
# job: a damaged sample (damage + normalize group), per-sample alignment and matching
# (correspond group), the group stages, export (export group) and the local figure rules.
samples: tests/slurm/samples.tsv
resolution: {low: 60, high: 160}
align: {estimate_scale: true, max_iter: 40}
match: {max_points: 300, max_iter: 40, beta: 0.5, lam: 0.5}
cluster: {n_clusters: 1, min_cluster_size: 4}
damage: {samples: [b3], fraction: 0.12, mode: cut}
