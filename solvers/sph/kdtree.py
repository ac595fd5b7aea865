"""k-d tree partition of the x-y plane for the distributed SPH solver (issue 7, study Section 2.1.2).

The plane is cut recursively by straight lines: a node holding ``n`` ranks is split across the longer
side of its fluid particles' bounding box into a left part for ``floor(n/2)`` ranks and a right part
for ``ceil(n/2)`` ranks, at the coordinate where the fluid-particle count splits in the same
proportion. Any rank count works (not only powers of two). Leaves are rectangles that tile the whole
plane (the outer ones reach to +/- infinity), so every point -- fluid or boundary particle -- has
exactly one owner: the rank whose rectangle holds it (left of a cut means ``coord < split``). The z
axis is never cut: the flow is thin compared with its horizontal extent.

The split coordinates are found from counts only, so the same code builds the tree serially (counts of
local arrays) or across MPI ranks (counts summed by an ``allreduce``) without gathering positions:
each refinement evaluates ``NCUT`` candidate cuts at once (one reduction), narrowing the bracket by
``NCUT + 1`` per round until the count is exact or the bracket is below ``1e-9`` of the extent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NCUT = 31          # candidate cuts per reduction round
MAX_ROUNDS = 12    # 32^12: far below round-off of any coordinate


@dataclass
class KDTree:
    """Internal nodes ``axis/split/left/right`` (child >= 0: node index; child < 0: leaf of rank
    ``-1 - child``) and the leaf rectangles ``boxes[r] = (xlo, xhi, ylo, yhi)`` in m."""

    axis: np.ndarray
    split: np.ndarray
    left: np.ndarray
    right: np.ndarray
    boxes: np.ndarray
    nranks: int

    def owner(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Rank owning each point (descends the tree; ``coord < split`` goes left)."""
        n = x.shape[0]
        if self.nranks == 1 or self.axis.size == 0:
            return np.zeros(n, np.int64)
        node = np.zeros(n, np.int64)
        active = np.ones(n, bool)
        while active.any():
            idx = np.flatnonzero(active)
            nd = node[idx]
            c = np.where(self.axis[nd] == 0, x[idx], y[idx])
            nxt = np.where(c < self.split[nd], self.left[nd], self.right[nd])
            node[idx] = nxt
            active[idx] = nxt >= 0
        return -1 - node

    def distance2(self, x: np.ndarray, y: np.ndarray, rank: int) -> np.ndarray:
        """Squared x-y distance (m^2) from each point to the rectangle of ``rank`` (0 inside)."""
        xlo, xhi, ylo, yhi = self.boxes[rank]
        dx = np.maximum(np.maximum(xlo - x, x - xhi), 0.0)
        dy = np.maximum(np.maximum(ylo - y, y - yhi), 0.0)
        return dx * dx + dy * dy

    def neighbours(self, rank: int, radius: float) -> list[int]:
        """Ranks whose rectangle comes within ``radius`` of ``rank``'s rectangle."""
        a = self.boxes[rank]
        out = []
        for r in range(self.nranks):
            if r == rank:
                continue
            b = self.boxes[r]
            gx = max(b[0] - a[1], a[0] - b[1], 0.0)
            gy = max(b[2] - a[3], a[2] - b[3], 0.0)
            if gx * gx + gy * gy <= radius * radius:
                out.append(r)
        return out


def _local_sum(v):
    return np.asarray(v, dtype=np.float64)


def _local_max(v):
    return np.asarray(v, dtype=np.float64)


def build(x: np.ndarray, y: np.ndarray, nranks: int, reduce_sum=None, reduce_max=None,
          weights: np.ndarray | None = None) -> KDTree:
    """k-d tree of ``nranks`` leaves balancing the points ``(x, y)`` (the fluid particles, m), or
    their ``weights`` (a cost per point, default 1).

    ``reduce_sum`` / ``reduce_max`` combine small float arrays over the ranks (``None``: the points
    are all there is). Every rank must call this with the same ``nranks``: the reductions are
    collective and happen in the same order on every rank.
    """
    if nranks < 1:
        raise ValueError(f"k-d tree for {nranks} ranks: need at least 1")
    rsum = reduce_sum or _local_sum
    rmax = reduce_max or _local_max
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    w = np.ones(x.shape[0]) if weights is None else np.asarray(weights, np.float64)
    nint = max(nranks - 1, 0)
    axis = np.zeros(nint, np.int64)
    split = np.zeros(nint, np.float64)
    left = np.zeros(nint, np.int64)
    right = np.zeros(nint, np.int64)
    boxes = np.zeros((nranks, 4))
    counter = [0]

    def node(sel, r0, n, rect):
        if n == 1:
            boxes[r0] = rect
            return -1 - r0
        k = counter[0]
        counter[0] += 1
        xs, ys, ws = x[sel], y[sel], w[sel]
        big = np.finfo(np.float64).max
        # bounding box of the node's points: max(x), max(-x), max(y), max(-y), count
        bb = rmax([xs.max() if xs.size else -big, -xs.min() if xs.size else -big,
                   ys.max() if ys.size else -big, -ys.min() if ys.size else -big])
        total = float(rsum([ws.sum()])[0])
        if total > 0:
            ext = (bb[0] + bb[1], bb[2] + bb[3])
            ax = 0 if ext[0] >= ext[1] else 1
            lo, hi = (-bb[1], bb[0]) if ax == 0 else (-bb[3], bb[2])
        else:  # no points: halve the finite part of the rectangle (or the origin)
            ax = 0
            lo = rect[0] if np.isfinite(rect[0]) else 0.0
            hi = rect[1] if np.isfinite(rect[1]) else lo
        nl = n // 2
        target = total * nl / n
        if weights is None:
            target = round(target)
        c = xs if ax == 0 else ys
        s = _find_cut(c, ws, lo, hi, target, rsum)
        axis[k], split[k] = ax, s
        rl, rr = list(rect), list(rect)
        if ax == 0:
            rl[1] = rr[0] = s
        else:
            rl[3] = rr[2] = s
        ml = c < s
        idx = np.flatnonzero(sel)
        sl = np.zeros_like(sel)
        sr = np.zeros_like(sel)
        sl[idx[ml]] = True
        sr[idx[~ml]] = True
        left[k] = node(sl, r0, nl, rl)
        right[k] = node(sr, r0 + nl, n - nl, rr)
        return k

    inf = np.inf
    node(np.ones(x.shape[0], bool), 0, nranks, [-inf, inf, -inf, inf])
    return KDTree(axis, split, left, right, boxes, nranks)


def _find_cut(c: np.ndarray, w: np.ndarray, lo: float, hi: float, target: float, rsum) -> float:
    """A cut s with count(c < s) (the weight ``w`` below s) as close to ``target`` as the distinct
    coordinates allow.

    The bracket [a, b] (count(< a) <= target < count(< b)) is narrowed by NCUT candidates per
    reduction; candidates are never equal to a lattice coordinate except by chance, so a lattice
    plane of particles is kept whole.
    """
    if hi <= lo:
        return float(hi) + (abs(hi) * 1e-12 + 1e-12) if target > 0 else float(lo)
    a, b = float(lo), float(np.nextafter(hi, np.inf))  # count(< a) <= target < count(< b)
    order = np.argsort(c, kind="stable")
    cs = c[order]
    cw = np.concatenate([[0.0], np.cumsum(w[order])])  # weight of the first k sorted points
    ca = float(rsum([w[c < a].sum()])[0])
    tol = 1e-9 * (hi - lo)
    best_s, best_err = a, abs(ca - target)
    for _ in range(MAX_ROUNDS):
        cuts = np.linspace(a, b, NCUT + 2)[1:-1]
        counts = rsum(cw[np.searchsorted(cs, cuts, side="left")])
        for s, cnt in zip(cuts, counts):
            err = abs(cnt - target)
            if err < best_err:
                best_s, best_err = float(s), err
        if best_err == 0 or b - a <= tol:
            break
        # new bracket: last cut at or below the target, first one above it
        below = np.flatnonzero(counts <= target)
        above = np.flatnonzero(counts > target)
        na = cuts[below[-1]] if below.size else a
        nb = cuts[above[0]] if above.size else b
        a, b = float(na), float(nb)
    return best_s
