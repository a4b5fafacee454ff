"""The normal texture (seed section 4.4.2): smooth normals without shading seams.

1. Every sample gets a normal by central differences of the reconstructed
   field at its nearest lattice neighbours ``P +- h e_i``, ``h`` the edge of the
   smallest leaf touching the sample (one-sided on the box faces).
2. Top-down, level by level, every sample lying on an edge or face of a leaf
   (a T-junction: it is a corner of finer leaves only) is re-estimated by
   interpolating that leaf's corner normals (linear on edges, bilinear on
   faces). Coarser leaves go first, so a coarse leaf's corners are final when
   its samples are fixed; the finer leaf across the face then interpolates
   exactly the coarse leaf's bilinear normal there, and the trilinear normal
   the shader reconstructs is continuous across coarse/fine boundaries.

Storage is per leaf corner, like the distances in ``adf_leaves`` (8 per leaf):

* ``rgb8`` (seed, default): each normal quantised to 8 bits per channel,
  ``q = round(127 n) + 128`` in 1..255, packed as the exact float
  ``qx + 256 qy + 65536 qz`` (24 bits); 4 normals per RGBA32F texel, 2 texels
  per leaf. Logical 24 bytes per leaf (+75 % over the 32 bytes of distances,
  as in the seed); continuity holds up to the quantisation (~1/127).
* ``float``: float32 xyz (w = 0), 8 RGBA32F texels per leaf; continuity is
  exact up to float32 rounding.
* ``oct16``: octahedral 2 x 8 bits (``ox + 256 oy``, :func:`.bricks.encode_oct16`),
  exact floats, 4 per RGBA32F texel, 2 texels per leaf: the ``brick`` layout's
  format (its coarse leaves here, the brick lattice points in ``adf_brick_normals``).
"""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF
from ..core.crack_free import t_junction_hosts
from ..core.sampling import sample, trilinear_weights
from . import query_model
from .bricks import decode_oct16, encode_oct16
from .texture_layout import fetch

NORMAL_FORMATS = ("rgb8", "float", "oct16")
#: ``adf_normal_mode`` uniform: 0 no normal texture, then one per format.
NORMAL_MODE = {"none": 0, "rgb8": 1, "float": 2, "oct16": 3}
#: RGBA32F texels per leaf of each format.
TEXELS_PER_LEAF = {"rgb8": 2, "float": 8, "oct16": 2}
#: Logical bytes per leaf-corner normal of each format (rgb8: the seed's 24-bit texel).
LOGICAL_BYTES_PER_NORMAL = {"rgb8": 3, "float": 12, "oct16": 2}


def _lattice_adf(adf: ADF) -> ADF:
    """The same octree on the domain [0, 2^L]^3, where lattice points are exact mesh points."""
    return ADF(
        origin=np.zeros(3), size=float(1 << adf.max_level), max_level=adf.max_level, kind=adf.kind,
        leaf_level=adf.leaf_level, sample_value=adf.sample_value,
        derived=(adf.leaf_coord, adf.sample_key, adf.leaf_corner),
    )


def central_difference_normals(adf: ADF) -> np.ndarray:
    """(S, 3) float64 unit normals of every sample by central differences (step 1)."""
    n = 1 << adf.max_level
    span = np.left_shift(np.int64(1), adf.max_level - adf.leaf_level.astype(np.int64))
    h = np.full(adf.sample_count, n, dtype=np.int64)
    np.minimum.at(h, adf.leaf_corner.ravel(), np.repeat(span, 8))
    p = adf.sample_lattice
    unit = _lattice_adf(adf)
    g = np.zeros((len(p), 3))
    for axis in range(3):
        hi, lo = p.copy(), p.copy()
        hi[:, axis] = np.minimum(p[:, axis] + h, n)
        lo[:, axis] = np.maximum(p[:, axis] - h, 0)
        g[:, axis] = (sample(unit, hi) - sample(unit, lo)) / (hi[:, axis] - lo[:, axis])
    return _normalise(g)


def _normalise(g: np.ndarray) -> np.ndarray:
    """Unit rows of (N, 3) ``g``; a zero row (a flat field) becomes +z rather than NaN."""
    norm = np.linalg.norm(g, axis=1, keepdims=True)
    out = np.divide(g, norm, out=np.zeros_like(g), where=norm > 0)
    out[norm[:, 0] == 0] = (0.0, 0.0, 1.0)
    return out


def smooth_sample_normals(adf: ADF) -> np.ndarray:
    """(S, 3) float64 sample normals after the top-down T-junction re-estimation (step 2).

    Not renormalised after interpolation: the interpolated value is what keeps
    the two sides of a face equal; the shader normalises after its trilinear.
    """
    normal = central_difference_normals(adf)
    p = adf.sample_lattice
    # The same T-junctions the C0 constraint rewrites, coarse to fine, so a host's normals are final when used.
    for level, samples, host in t_junction_hosts(adf):
        s = 1 << (adf.max_level - level)
        t = (p[samples] - adf.leaf_coord[host] * s) / s
        normal[samples] = np.einsum("kc,kcj->kj", trilinear_weights(t), normal[adf.leaf_corner[host]])
    return normal


def encode_rgb8(n: np.ndarray) -> np.ndarray:
    """(...,) float32 exact 24-bit packing of (..., 3) normals in [-1, 1]: qx + 256 qy + 65536 qz."""
    q = (np.clip(np.rint(np.asarray(n, dtype=np.float64) * 127.0), -127, 127) + 128).astype(np.int64)
    return (q[..., 0] + 256 * q[..., 1] + 65536 * q[..., 2]).astype(np.float32)


def decode_rgb8(v: np.ndarray) -> np.ndarray:
    """(..., 3) float64 normals of packed (...,) values (inverse of :func:`encode_rgb8` up to rounding)."""
    v = np.asarray(v).astype(np.int64)
    q = np.stack([v & 255, (v >> 8) & 255, v >> 16], axis=-1)
    return (q - 128) / 127.0


def leaf_normal_texels(adf: ADF, fmt: str, sample_normal: np.ndarray | None = None) -> np.ndarray:
    """(N * TEXELS_PER_LEAF[fmt], 4) float32 texels of every leaf's 8 corner normals, leaf order.

    ``sample_normal``: (S, 3) :func:`smooth_sample_normals`, when the caller already has them.
    """
    if fmt not in NORMAL_FORMATS:
        raise ValueError(f"normal_format must be one of {', '.join(NORMAL_FORMATS)}, got {fmt!r}")
    normal = smooth_sample_normals(adf) if sample_normal is None else sample_normal
    corner = normal[adf.leaf_corner]  # (N, 8, 3)
    if fmt == "rgb8":
        return encode_rgb8(corner).reshape(-1, 4)
    if fmt == "oct16":
        return encode_oct16(corner).astype(np.float32).reshape(-1, 4)
    texels = np.zeros((adf.leaf_count * 8, 4), dtype=np.float32)
    texels[:, :3] = corner.reshape(-1, 3)
    return texels


def corner_normals(pack, leaf: np.ndarray) -> np.ndarray:
    """(K, 8, 3) float64 corner normals of leaves, decoded from ``adf_normals`` as the shader does."""
    mode = int(pack.uniforms["adf_normal_mode"])
    tex = pack.textures["adf_normals"]
    leaf = np.asarray(leaf, dtype=np.int64)
    if mode == NORMAL_MODE["oct16"]:
        out = np.empty((len(leaf), 8, 3))
        own = leaf >= 0
        packed = np.concatenate([fetch(tex, 2 * leaf[own]), fetch(tex, 2 * leaf[own] + 1)], axis=1)
        out[own] = decode_oct16(packed.astype(np.int64))
        if not own.all():
            texel, _ = query_model.brick_texels(pack, leaf[~own])
            v = query_model.atlas_fetch(pack.textures["adf_brick_normals"], texel)
            out[~own] = decode_oct16(np.rint(v.astype(np.float64) * 65535).astype(np.int64))
        return out
    if mode == NORMAL_MODE["rgb8"]:
        packed = np.concatenate([fetch(tex, 2 * leaf), fetch(tex, 2 * leaf + 1)], axis=1)  # (K, 8)
        return decode_rgb8(packed)
    if mode == NORMAL_MODE["float"]:
        return fetch(tex, 8 * leaf[:, None] + np.arange(8)[None, :])[..., :3].astype(np.float64)
    raise ValueError("this pack has no normal texture (pack(..., normals=True))")


def smooth_normal(adf: ADF, pack, points: np.ndarray) -> np.ndarray:
    """(N, 3) float64 unit smooth normals at (N, 3) mesh-space ``points``: the ``adf_smooth_normal`` reference.

    The leaf comes from the GPU query model (a fresh query per point, resume
    level 1); the normal is the trilinear blend of its 8 corner normals,
    normalised. Without a normal texture it is the normalised field gradient,
    as in the shader.
    """
    u = (np.asarray(points, dtype=np.float64).reshape(-1, 3) - adf.origin) / adf.size
    if int(pack.uniforms["adf_normal_mode"]) == NORMAL_MODE["none"]:
        return _normalise(query_model.gradient(pack, u, 1, adf.size)[0])
    res = query_model.query(pack, u, 1)
    t = query_model.local_coords(u, res, adf.max_level)
    blended = np.einsum("nc,ncj->nj", query_model.trilinear_weights(t), corner_normals(pack, res.leaf))
    return _normalise(blended)
