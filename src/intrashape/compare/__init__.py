"""Intra-class comparison of restored shapes (Lu et al., Sec. 5).

One concept a module, plain functions on arrays in template order (point k of every shape is
template point k):

``distances``     RMS distance matrix and its dendrogram order             (Sec. 5, Fig. 18)
``tensor``        similarity tensor of pairwise deformation fields, its
                  factored Tucker (HOSVD, HOOI) and CP decompositions, PCA  (Secs. 1.4, 5, 6)
``separation``    how well an embedding separates known labels (ARI, 1-NN)
``coclustering``  ``CrossAssociations``: parameter-free MDL co-clustering   (Sec. 5.2.1; KDD 2004)
``spatial``       neighbour graphs of template points, contiguity          (Sec. 6.2)
``regions``       identifiable regions: displacements, RPCA filter,       (Alg. 3,
                  binarisation, co-clustering                               Figs. 19, 23, 24)
``planted``       seeded synthetic ground truth (planted blocks, bulges, low-rank shapes)

This file imports none of them, so a rule depends only on the modules its stage uses.
"""
