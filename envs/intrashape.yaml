# Environment of every rule (`--sdm conda`). The library itself is not installed here: it is
# installed, editable, into the Python that runs Snakemake (`bash install.sh`), and Snakemake
# passes that interpreter's sys.path on to every rule script (rules/common.smk).
# tensorly and scikit-learn serve the coming comparison stage (Sec. 5: tensor decomposition,
# k-means/ARI); open3d the exact point-to-mesh distances of the evaluation.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python =3.11
  - numpy >=1.26
  - scipy >=1.11
  - pandas >=2.0
  - matplotlib-base >=3.8
  - pillow >=10
  - scikit-image >=0.22
  - scikit-learn >=1.3
  - threadpoolctl >=3.1
  - trimesh >=4.0
  - tensorly >=0.8
  - pyyaml >=6
  - jsonschema >=4
  - pip
  - pip:
      - pymeshlab>=2023.12
      - open3d>=0.18
