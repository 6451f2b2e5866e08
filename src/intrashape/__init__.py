"""intrashape: intra-class shape analysis after Lu, Zheng, Takamatsu, Nishino and Ikeuchi.

The library holds every algorithm of the workflow as plain functions on numpy arrays; the
Snakemake rules under ``rules/`` only call them. One module per concept:

``io``           reading and writing 2D silhouettes/contours and 3D meshes/point clouds
``normalize``    centring and RMS scaling (Eq. 8), similarity transforms
``template``     template choice, region of interest, uniform sampling (Sec. 3.2.1)
``align``        multi-start rigid ICP (Sec. 3.2.1)
``deform``       non-rigid deformation of the template (Eq. 9, Sec. 5.1)
``correspond``   nearest neighbours with a threshold, null points (Alg. 1, Sec. 3.2.2)
``matrix``       the data matrix D and the observed mask Omega (Eqs. 12-14)
``rpca``         masked and plain Robust PCA (Eqs. 7, 15, Alg. 2)
``cluster``      hierarchical clustering and bottom-up enlargement (Sec. 4.1)
``merge``        confidence and confidence-weighted merging (Sec. 4.1.2)
``damage``       seeded synthetic damage with known truth (Sec. 3.4.1)
``evaluate``     errors against known truth
``figures``      every plot, each a function taking arrays and a path
"""

__version__ = "0.1.0"
