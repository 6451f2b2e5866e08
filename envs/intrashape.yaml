# Environment of every rule. The library itself is put on PYTHONPATH by rules/common.smk.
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
  - trimesh >=4.0
  - tensorly >=0.8
  - pyyaml >=6
  - jsonschema >=4
  - pip
  - pip:
      - pymeshlab>=2023.12
      - open3d>=0.18
