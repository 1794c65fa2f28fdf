"""An 80-section geodesic grid on the sphere, for MAG_CAL_PROGRESS's completion mask.

Like ArduPilot's AP_GeodesicGrid: an icosahedron (20 triangles) with each triangle split in
four at its edge midpoints, giving 80 spherical triangles. Section numbers are this module's
(icosahedron faces in a fixed order, four children each); the mask layout is MAVLink's:
section s sets bit s % 8 of byte s // 8 of the 10-byte `completion_mask`.

Built once at import from constants (immutable arrays); pure numpy.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

N_SECTIONS = 80
MASK_BYTES = 10


def _triangles() -> np.ndarray:
    phi = (1.0 + math.sqrt(5.0)) / 2.0
    verts = []
    for s1, s2 in itertools.product((-1.0, 1.0), repeat=2):
        verts += [(0.0, s1, s2 * phi), (s1, s2 * phi, 0.0), (s2 * phi, 0.0, s1)]
    v = np.array(verts) / math.sqrt(1.0 + phi * phi)
    faces = [f for f in itertools.combinations(range(12), 3)
             if all(abs(np.linalg.norm(v[a] - v[b]) - 2.0 / math.sqrt(1.0 + phi * phi)) < 1e-9
                    for a, b in itertools.combinations(f, 2))]
    tris = []
    for i, j, k in faces:
        a, b, c = v[i], v[j], v[k]
        if np.dot(np.cross(b - a, c - a), a + b + c) < 0:
            b, c = c, b                                   # counter-clockwise seen from outside
        ab, bc, ca = (_unit(a + b), _unit(b + c), _unit(c + a))
        tris += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
    return np.array(tris)                                 # (80, 3, 3)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


_TRIS = _triangles()
_TRIS.setflags(write=False)
# Inward edge normals: v is in triangle t iff v·n >= 0 for its three edges.
_EDGE_NORMALS = np.stack([np.cross(_TRIS[:, 0], _TRIS[:, 1]), np.cross(_TRIS[:, 1], _TRIS[:, 2]),
                          np.cross(_TRIS[:, 2], _TRIS[:, 0])], axis=1)          # (80, 3 edges, 3)
_EDGE_NORMALS.setflags(write=False)


def sections(vectors) -> np.ndarray:
    """Section index (0..79) of each direction in an (n, 3) array; -1 for a zero vector."""
    v = np.atleast_2d(np.asarray(vectors, dtype=float))
    d = np.einsum("tej,nj->nte", _EDGE_NORMALS, v)                               # (n, 80, 3)
    inside = (d >= -1e-12).all(axis=2)
    idx = np.where(inside.any(axis=1), inside.argmax(axis=1), -1)
    idx[np.linalg.norm(v, axis=1) == 0] = -1
    return idx


def completion_mask(vectors) -> bytes:
    """MAG_CAL_PROGRESS completion_mask (10 bytes) of the sections the directions fall in."""
    mask = bytearray(MASK_BYTES)
    for s in np.unique(sections(vectors)) if len(vectors) else ():
        if s >= 0:
            mask[s // 8] |= 1 << (s % 8)
    return bytes(mask)


def coverage(vectors) -> float:
    """Fraction of the 80 sections holding at least one of the directions."""
    if len(vectors) == 0:
        return 0.0
    s = np.unique(sections(vectors))
    return float(np.count_nonzero(s >= 0)) / N_SECTIONS
