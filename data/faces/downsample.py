"""Make the bundled homologous face meshes from the 12 facefuns composites.

Usage: python data/faces/downsample.py SRC_DIR OUT_DIR

The 12 composites share one 30,204-vertex topology. We decimate their mean shape once with
pymeshlab's quadric edge collapse with ``optimalplacement=False`` so that every kept vertex is an
original vertex, map each kept vertex to its original index, and apply the same vertex subset and
the same triangles to all 12 faces. The bundled meshes therefore stay homologous: vertex k of
every file is the same anatomical point, and ``vertex_index.txt`` gives its index in the originals.
(``data/towers/make_towers.py`` reuses :func:`homologous_subset` for its smaller towers.)
"""

import sys
from pathlib import Path

import numpy as np


def homologous_subset(vertices, faces, target_faces):
    """Vertex subset and triangles of the decimated mean of homologous meshes.

    Parameters
    ----------
    vertices : (n_meshes, n_vertices, 3) float array
        Homologous meshes (vertex k the same point on each).
    faces : (n_faces, 3) int array
        Their common triangles.
    target_faces : int
        Triangles of the decimated mesh.

    Returns
    -------
    index : (n_kept,) int array
        Original index of each kept vertex.
    kept_faces : (n_kept_faces, 3) int array
        Triangles over the kept vertices.
    """
    import pymeshlab
    from scipy.spatial import cKDTree

    mean = np.mean(vertices, axis=0)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=mean, face_matrix=np.asarray(faces)))
    ms.meshing_decimation_quadric_edge_collapse(
        targetfacenum=int(target_faces),
        optimalplacement=False,
        preservetopology=True,
        preserveboundary=True,
        planarquadric=True,
    )
    kept = ms.current_mesh()
    dist, index = cKDTree(mean).query(kept.vertex_matrix())
    assert dist.max() < 1e-6 and len(np.unique(index)) == len(index)
    return index, kept.face_matrix()


if __name__ == "__main__":
    import trimesh

    src, out = Path(sys.argv[1]), Path(sys.argv[2])
    paths = sorted(src.glob("*.ply"))
    meshes = [trimesh.load(p, process=False) for p in paths]
    index, kept_faces = homologous_subset(
        np.array([m.vertices for m in meshes]), meshes[0].faces, 10000
    )
    for path, mesh in zip(paths, meshes, strict=True):
        small = trimesh.Trimesh(mesh.vertices[index], kept_faces, process=False)
        small.export(out / path.name, encoding="binary")
    np.savetxt(out / "vertex_index.txt", index, fmt="%d")
