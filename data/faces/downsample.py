"""Make the bundled homologous face meshes from the 12 facefuns composites.

Usage: python data/faces/downsample.py SRC_DIR OUT_DIR

The 12 composites share one 30,204-vertex topology. We decimate their mean shape once with
pymeshlab's quadric edge collapse with ``optimalplacement=False`` so that every kept vertex is an
original vertex, map each kept vertex to its original index, and apply the same vertex subset and
the same triangles to all 12 faces. The bundled meshes therefore stay homologous: vertex k of
every file is the same anatomical point, and ``vertex_index.txt`` gives its index in the originals.
"""

import sys
from pathlib import Path

import numpy as np
import pymeshlab
import trimesh
from scipy.spatial import cKDTree

src, out = Path(sys.argv[1]), Path(sys.argv[2])
paths = sorted(src.glob("*.ply"))
meshes = [trimesh.load(p, process=False) for p in paths]
mean = np.mean([m.vertices for m in meshes], axis=0)
ms = pymeshlab.MeshSet()
ms.add_mesh(pymeshlab.Mesh(vertex_matrix=mean, face_matrix=meshes[0].faces))
ms.meshing_decimation_quadric_edge_collapse(
    targetfacenum=10000,
    optimalplacement=False,
    preservetopology=True,
    preserveboundary=True,
    planarquadric=True,
)
kept = ms.current_mesh()
dist, index = cKDTree(mean).query(kept.vertex_matrix())
assert dist.max() < 1e-6 and len(np.unique(index)) == len(index)
for path, mesh in zip(paths, meshes, strict=True):
    small = trimesh.Trimesh(mesh.vertices[index], kept.face_matrix(), process=False)
    small.export(out / path.name, encoding="binary")
np.savetxt(out / "vertex_index.txt", index, fmt="%d")
