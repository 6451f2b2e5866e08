# Demo: the 12 bundled homologous 3D composite faces (data/faces), four of them damaged.
# Every other key takes its default (schemas/config.schema.yaml documents each): the demo runs
# as a user's first run on their own group would, untuned.
samples: data/faces/samples.tsv
seed: 0
damage:
  samples: [f26, f56, m36, m66]
  fraction: 0.15
  mode: cut
