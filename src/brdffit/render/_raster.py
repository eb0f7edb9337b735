r"""A tiled z-buffer rasterizer: edge functions, barycentrics, perspective-correct weights.

Input is a projected mesh: pixel coordinates ``xy (V, 2)`` (``(0, 0)`` is the
top-left image corner; the centre of pixel ``(row j, column i)`` is
``(i + 0.5, j + 0.5)``), depth ``z (V,)`` and the perspective divisor ``w (V,)``
(``1`` for an orthographic camera, the view depth for a perspective one).

For a triangle ``(v0, v1, v2)`` and a pixel centre ``p`` the edge function is

.. math:: E(a, b; p) = (b_x - a_x)(p_y - a_y) - (b_y - a_y)(p_x - a_x),

and the screen-space barycentrics are ``l0 = E(v1, v2; p) / A``,
``l1 = E(v2, v0; p) / A``, ``l2 = E(v0, v1; p) / A`` with ``A = E(v0, v1; v2)``
(twice the signed area). ``p`` is covered when all three are ``>= -16 eps`` (edges
are inclusive up to rounding; the z-buffer breaks ties toward the lower face index). Attributes are
interpolated with the **perspective-correct** weights

.. math:: b_k = \frac{l_k / w_k}{\sum_j l_j / w_j},

which equal ``l_k`` for an orthographic camera; the depth tested is
``sum_k b_k z_k``.

Visibility is found tile by tile (``tile x tile`` pixels): each tile keeps the
faces whose pixel bounding box meets it, and one ``lax.while_loop`` visits them
``chunk`` at a time, a batch of tiles per step, so memory is ``O(tiles x faces)``
booleans plus ``O(batch x tile^2 x chunk)`` per step, and the work per pixel is
proportional to the number of faces near it rather than to all faces. Visibility (which face wins a
pixel) is piecewise constant and carries no gradient; the barycentrics of the
winning face are recomputed afterwards and differentiate normally.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import Array, lax

from .._safe import eps

__all__ = ["Fragments", "rasterize", "interpolate", "pixel_centers"]

#: Twice the smallest screen area (pixel^2) of a face that is rasterized.
_MIN_AREA2 = 1e-10

#: Faces per block in the two-level selection of candidate faces.
_BLOCK = 32

#: Tiles per step of the visibility loop: 1/_BATCHES of the tiles, at least _MIN_BATCH
#: (compile and run times against the former levels: benchmarks/results/startup.md).
_BATCHES = 16
_MIN_BATCH = 16


class Fragments(NamedTuple):
    """Per-pixel result of :func:`rasterize`, rows top to bottom.

    Attributes:
        face: ``(H, W)`` int32 index of the visible face, ``-1`` for background.
        bary: ``(H, W, 3)`` perspective-correct barycentric weights (0 on background).
        depth: ``(H, W)`` depth of the visible surface (``inf`` on background).
    """

    face: Array
    bary: Array
    depth: Array

    @property
    def mask(self) -> Array:
        return self.face >= 0


def pixel_centers(size: int, dtype) -> Array:
    """``(size, size, 2)`` pixel centre coordinates ``(i + 0.5, j + 0.5)``, row j, column i."""
    c = jnp.arange(size, dtype=dtype) + 0.5
    x, y = jnp.meshgrid(c, c, indexing="xy")
    return jnp.stack([x, y], axis=-1)


def _coefficients(xy: Array, z: Array, w: Array, faces: Array):
    """Per-face affine coefficients of ``l_k`` and of the depth numerator/denominator.

    Returns ``(coef (F, 5, 3), area2 (F,))`` where row ``r`` of ``coef`` holds
    ``(a, b, c)`` with ``value_r(p) = a p_x + b p_y + c`` for ``r`` = l0, l1, l2,
    ``sum l_k / w_k`` and ``sum l_k z_k / w_k``.
    """
    x = xy[faces, 0]  # (F, 3)
    y = xy[faces, 1]
    area2 = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (y[:, 1] - y[:, 0]) * (x[:, 2] - x[:, 0])
    ok = jnp.abs(area2) > _MIN_AREA2
    inv_a = jnp.where(ok, 1.0 / jnp.where(ok, area2, 1.0), 0.0)
    rows = []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3  # l_k = E(v_i, v_j; p) / A
        a = -(y[:, j] - y[:, i]) * inv_a
        b = (x[:, j] - x[:, i]) * inv_a
        c = (-(x[:, j] - x[:, i]) * y[:, i] + (y[:, j] - y[:, i]) * x[:, i]) * inv_a
        rows.append(jnp.stack([a, b, c], axis=-1))
    lk = jnp.stack(rows, axis=1)  # (F, 3, 3): [face, k, (a, b, c)]
    inv_w = 1.0 / w[faces]  # (F, 3)
    q = jnp.sum(lk * inv_w[:, :, None], axis=1)  # sum_k l_k / w_k
    zq = jnp.sum(lk * (z[faces] * inv_w)[:, :, None], axis=1)  # sum_k l_k z_k / w_k
    return jnp.concatenate([lk, q[:, None], zq[:, None]], axis=1), area2


def _gather_rows(table: Array, idx: Array) -> Array:
    """``table[idx]`` for a ``(N, K)`` table, one column at a time: ``idx.shape + (K,)``.

    XLA's CPU gather of whole rows is much slower than K gathers of scalars
    (benchmarks/results/notes.md).
    """
    return jnp.stack([table[:, k][idx] for k in range(table.shape[1])], axis=-1)


def _eval(coef: Array, px: Array, py: Array) -> Array:
    return coef[..., 0] * px + coef[..., 1] * py + coef[..., 2]


def _visibility(xy, z, w, faces, size: int, tile: int, chunk: int, cull_backfaces: bool):
    """Winning face index per pixel, ``(size, size)`` int32, ``-1`` for background."""
    n_faces = faces.shape[0]
    dtype = xy.dtype
    # Edges are inclusive up to a few rounding errors of the affine edge functions, so
    # a pixel centre exactly on an edge is covered and shared edges leave no gaps.
    tol = 16 * eps(dtype)
    coef, area2 = _coefficients(xy, z, w, faces)
    zf = z[faces]
    valid = (jnp.abs(area2) > _MIN_AREA2) & jnp.all(zf > 0, axis=1) & jnp.all(w[faces] > 0, axis=1)
    if cull_backfaces:
        # Counter-clockwise seen from outside is clockwise in y-down pixel coordinates.
        valid &= area2 < 0
    valid &= jnp.all(jnp.isfinite(xy[faces]), axis=(1, 2))

    # Pixel index range covered by each face's bounding box (centres at i + 0.5).
    fx, fy = xy[faces, 0], xy[faces, 1]
    big = float(size + tile)
    i0 = jnp.ceil(jnp.clip(fx.min(1), -big, big) - 0.5)
    i1 = jnp.floor(jnp.clip(fx.max(1), -big, big) - 0.5)
    j0 = jnp.ceil(jnp.clip(fy.min(1), -big, big) - 0.5)
    j1 = jnp.floor(jnp.clip(fy.max(1), -big, big) - 0.5)
    valid &= (i1 >= jnp.maximum(i0, 0)) & (i0 <= size - 1) & (j1 >= jnp.maximum(j0, 0))
    valid &= j0 <= size - 1
    nt = -(-size // tile)
    tx0 = (jnp.maximum(i0, 0) // tile).astype(jnp.int32)
    tx1 = (jnp.minimum(i1, size - 1) // tile).astype(jnp.int32)
    ty0 = (jnp.maximum(j0, 0) // tile).astype(jnp.int32)
    ty1 = (jnp.minimum(j1, size - 1) // tile).astype(jnp.int32)
    t_idx = jnp.arange(nt, dtype=jnp.int32)
    # A face meets tile (ty, tx) iff its row range holds ty and its column range tx:
    # the (tiles x faces) overlap is the product of two (nt x faces) masks and is
    # never formed. Faces go in blocks of _BLOCK; the number of faces of block b
    # meeting each tile is one small matrix product, its running sum over blocks
    # locates "the k-th face of tile t", and a search inside that block finishes it.
    n_blocks = -(-n_faces // _BLOCK)
    pad = (0, n_blocks * _BLOCK - n_faces + _BLOCK)  # + one empty block, the sentinel
    ox = (t_idx[:, None] >= tx0[None]) & (t_idx[:, None] <= tx1[None]) & valid[None]
    oy = (t_idx[:, None] >= ty0[None]) & (t_idx[:, None] <= ty1[None])
    ox = lax.optimization_barrier(jnp.pad(ox, ((0, 0), pad)).reshape(nt, n_blocks + 1, _BLOCK))
    oy = lax.optimization_barrier(jnp.pad(oy, ((0, 0), pad)).reshape(nt, n_blocks + 1, _BLOCK))
    # Exact in float32: the counts are at most _BLOCK.
    per_block = jnp.einsum("ubk,vbk->uvb", oy.astype(jnp.float32), ox.astype(jnp.float32))
    per_block = lax.optimization_barrier(
        per_block[:, :, :n_blocks].reshape(nt * nt, n_blocks).astype(jnp.int32)
    )
    cum = jnp.pad(jnp.cumsum(per_block, axis=1), ((0, 0), (1, 0)))  # faces before block b
    cum = lax.optimization_barrier(cum)
    tile_y = jnp.repeat(t_idx, nt)
    tile_x = jnp.tile(t_idx, nt)

    # Pixel centres of each tile, (T, P).
    local = jnp.arange(tile, dtype=dtype)
    ly, lx = jnp.meshgrid(local, local, indexing="ij")
    ty, tx = jnp.meshgrid(t_idx.astype(dtype), t_idx.astype(dtype), indexing="ij")
    px = (tx.reshape(-1, 1) * tile + lx.reshape(1, -1)) + 0.5
    py = (ty.reshape(-1, 1) * tile + ly.reshape(1, -1)) + 0.5

    # An always-outside sentinel face at index F (l0 = -1 everywhere).
    sentinel = jnp.zeros((1, 5, 3), dtype).at[0, 0, 2].set(-1.0).at[0, 3, 2].set(1.0)
    coef_p = jnp.concatenate([coef, sentinel], axis=0)

    def select_one(row, ty_, tx_, k):
        """Index of the k-th (1-based) face meeting one tile; n_faces when there is none."""
        blk = jnp.searchsorted(row, k, side="left", method="scan") - 1  # block holding it
        blk = jnp.clip(blk, 0, n_blocks)
        rest = k - row[blk]  # its rank inside the block, 1-based
        bits = oy[ty_, blk] & ox[tx_, blk]  # (chunk, _BLOCK)
        inblock = jnp.cumsum(bits, axis=-1, dtype=jnp.int32)
        pos = jnp.argmax(inblock >= rest[:, None], axis=-1).astype(jnp.int32)
        face = blk.astype(jnp.int32) * _BLOCK + pos
        found = (k <= row[-1]) & (face < n_faces)
        return jnp.where(found, face, jnp.int32(n_faces))

    select = jax.vmap(select_one, in_axes=(0, 0, 0, None))

    def make_body(rows, tys, txs, pxs, pys):
        def body(state):
            p, zbuf, fbuf = state
            want = p * chunk + 1 + jnp.arange(chunk, dtype=jnp.int32)  # k-th face of the tile
            cand = select(rows, tys, txs, want)  # (A, chunk), F means none
            c = _gather_rows(coef_p.reshape(-1, 15), cand).reshape(cand.shape + (5, 3))
            pxe, pye = pxs[:, :, None], pys[:, :, None]
            l0 = _eval(c[:, None, :, 0], pxe, pye)
            l1 = _eval(c[:, None, :, 1], pxe, pye)
            l2 = _eval(c[:, None, :, 2], pxe, pye)
            q = _eval(c[:, None, :, 3], pxe, pye)
            zq = _eval(c[:, None, :, 4], pxe, pye)
            inside = (l0 >= -tol) & (l1 >= -tol) & (l2 >= -tol) & (q > 0)
            depth = jnp.where(inside, zq / jnp.where(inside, q, 1.0), jnp.inf)  # (A, P, chunk)
            k = jnp.argmin(depth, axis=-1)
            dmin = jnp.take_along_axis(depth, k[..., None], axis=-1)[..., 0]
            fid = jnp.take_along_axis(cand, k, axis=-1).astype(jnp.int32)  # (A, P)
            closer = dmin < zbuf
            return p + 1, jnp.where(closer, dmin, zbuf), jnp.where(closer, fid, fbuf)

        return body

    # Tiles differ a lot in how many faces they meet (silhouettes, poles), so each pass
    # p visits only the tiles that still have faces left, busiest first, a batch of
    # tiles per loop step. One loop body for every size: each body is compiled code.
    # A batch clamped at the end of the list repeats some tiles of the pass, which
    # changes nothing (the depth test is strict).
    n_tiles = nt * nt
    order = jnp.argsort(-cum[:, -1]).astype(jnp.int32)
    passes = ((cum[order, -1] + chunk - 1) // chunk).astype(jnp.int32)  # per tile, descending
    batch = min(n_tiles, max(_MIN_BATCH, n_tiles // _BATCHES))
    shape = (n_tiles, tile * tile)

    def step(state):
        p, start, zbuf, fbuf = state
        sel = lax.dynamic_slice(order, (start,), (batch,))
        body = make_body(cum[sel], tile_y[sel], tile_x[sel], px[sel], py[sel])
        _, zs, fs = body((p, zbuf[sel], fbuf[sel]))
        zbuf, fbuf = zbuf.at[sel].set(zs), fbuf.at[sel].set(fs)
        nxt = start + batch
        done = nxt >= jnp.sum(passes > p, dtype=jnp.int32)  # tiles needing pass p come first
        return jnp.where(done, p + 1, p), jnp.where(done, 0, nxt), zbuf, fbuf

    zero = jnp.int32(0)
    state = (zero, zero, jnp.full(shape, jnp.inf, dtype), jnp.full(shape, -1, jnp.int32))
    _, _, zbuf, fbuf = lax.while_loop(lambda s: s[0] < passes[0], step, state)
    img = fbuf.reshape(nt, nt, tile, tile).transpose(0, 2, 1, 3).reshape(nt * tile, nt * tile)
    return img[:size, :size]


@functools.partial(jax.jit, static_argnames=("size", "tile", "chunk", "cull_backfaces"))
def rasterize(
    xy: Array,
    z: Array,
    w: Array,
    faces: Array,
    size: int,
    *,
    tile: int = 16,
    chunk: int = 8,
    cull_backfaces: bool = True,
) -> Fragments:
    """Rasterize projected triangles into a ``size x size`` image with a z-buffer.

    Args:
        xy: ``(V, 2)`` pixel coordinates of the vertices.
        z: ``(V,)`` view depth (larger is farther); faces with a vertex at ``z <= 0`` are dropped.
        w: ``(V,)`` perspective divisor (``1`` orthographic, ``z`` perspective).
        faces: ``(F, 3)`` vertex indices.
        size: image side in pixels (static).
        tile, chunk: tile side in pixels and faces tested per step (static; speed only).
        cull_backfaces: drop faces that are clockwise on screen (counter-clockwise
            meshes seen from outside are kept).

    Returns:
        :class:`Fragments` with the visible face, perspective-correct barycentrics
        and depth of every pixel. Jittable; differentiable in the barycentrics.
    """
    dtype = xy.dtype
    sg = lax.stop_gradient
    face = _visibility(sg(xy), sg(z), sg(w), faces, size, tile, chunk, cull_backfaces)
    mask = face >= 0
    fsafe = jnp.where(mask, face, 0)
    coef, _ = _coefficients(xy, z, w, faces)
    c = _gather_rows(coef.reshape(-1, 15), fsafe).reshape(fsafe.shape + (5, 3))
    pc = pixel_centers(size, dtype)
    vals = _eval(c, pc[..., 0:1], pc[..., 1:2])  # (H, W, 5)
    lk, q, zq = vals[..., :3], vals[..., 3], vals[..., 4]
    inv_w = _gather_rows(1.0 / w[faces], fsafe)  # (H, W, 3)
    q_safe = jnp.where(mask, q, 1.0)
    bary = jnp.where(mask[..., None], lk * inv_w / q_safe[..., None], 0.0)
    depth = jnp.where(mask, zq / q_safe, jnp.inf)
    face, bary, depth = lax.optimization_barrier((face, bary, depth))  # keep gathers unfused
    return Fragments(face=face, bary=bary, depth=depth)


def interpolate(frags: Fragments, faces: Array, attr: Array) -> Array:
    """Interpolate per-vertex attributes ``attr (V, ...)`` over the pixels: ``sum_k b_k attr[v_k]``.

    This is Gouraud's rule: on an edge ``v1 -> v2`` split at distances ``a`` (from
    ``v1``) and ``b`` (to ``v2``), ``x = b/(a+b) v1 + a/(a+b) v2``. Background pixels get 0.
    """
    fsafe = jnp.where(frags.mask, frags.face, 0)
    trail = attr.shape[1:]
    flat = attr.reshape(attr.shape[0], -1)  # (V, D)
    b0, b1, b2 = frags.bary[..., 0], frags.bary[..., 1], frags.bary[..., 2]
    v0, v1, v2 = (faces[:, k][fsafe] for k in range(3))  # (H, W) vertex ids
    # One scalar gather per component (structure of arrays): see _gather_rows.
    cols = [
        b0 * flat[:, d][v0] + b1 * flat[:, d][v1] + b2 * flat[:, d][v2]
        for d in range(flat.shape[1])
    ]
    out = jnp.stack(cols, axis=-1).reshape(fsafe.shape + trail)
    m = frags.mask.reshape(frags.mask.shape + (1,) * len(trail))
    return jnp.where(m, out, 0.0)
