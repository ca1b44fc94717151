"""Which surface of the supports a point lies on: a geom, and a box's face.

A foothold is stored on a body (its anchor), but one body may hold several supports (the
static world holds the ground and every terrain piece) and one support several faces (a
wall's front, top and back). `SurfaceTable` names each: the geom's name, and for a box the
face, `wall:+x` (its own axes). The foot-contact record (`surfaces_visited` in the metrics)
names the surfaces the feet touched from these. It runs when a foot touches down, not
every tick: by a compiled kernel (kernels/surfaces.py) unless the kernels are off, with
`SurfaceTable.of_reference` in numpy, which the kernel mirrors.
"""

from __future__ import annotations

import numpy as np

from skitter.kernels import kernel

__all__ = ["SurfaceTable"]

# The engine's geom kinds this knows the shape of (MuJoCo's mjtGeom numbers); another kind
# is measured by its distance to the geom's centre less its bounding radius.
PLANE, SPHERE, CAPSULE, ELLIPSOID, CYLINDER, BOX = 0, 2, 3, 4, 5, 6
_FACES = ("+x", "+y", "+z", "-x", "-y", "-z")


class SurfaceTable:
    """The supports' surfaces, and which one a point on a body lies on."""

    def __init__(
        self,
        geoms: np.ndarray,
        kinds: np.ndarray,
        bodies: np.ndarray,
        sizes: np.ndarray,
        rbound: np.ndarray,
        geom_names: list[str],
        body_names: list[str],
        geom_xpos: np.ndarray,
        geom_xmat: np.ndarray,
    ) -> None:
        """`geoms` (G,) the support geoms' ids, `kinds`, `bodies`, `sizes` (G, 3), `rbound`
        and `geom_names` theirs; `body_names` every body's (a body's name names a support
        without geoms of its own: a cloth's node); `geom_xpos`, `geom_xmat` the engine's
        live pose arrays."""
        self.geoms, self.kinds, self.bodies = geoms, kinds, bodies
        self.sizes, self.rbound = sizes, rbound
        self.xpos, self.xmat = geom_xpos, geom_xmat
        names: list[str] = []
        self.first = np.zeros(len(geoms), dtype=np.int64)  # each geom's first surface
        for i, (kind, label) in enumerate(zip(kinds, geom_names, strict=True)):
            label = label or body_names[int(bodies[i])]
            self.first[i] = len(names)
            if kind == BOX:
                names.extend(f"{label}:{f}" for f in _FACES)
            else:
                names.append(label)
        # A support body without geoms of its own (a cloth's node) is its label's surface:
        # one per label, so a cloth's nodes are one surface.
        self.body_surface = np.full(len(body_names), -1, dtype=np.int64)
        with_geoms = set(bodies.tolist())
        for b, label in enumerate(body_names):
            if b in with_geoms or not label:
                continue
            if label not in names:
                names.append(label)
            self.body_surface[b] = names.index(label)
        self.names = tuple(names)
        self.rows = {int(b): np.nonzero(bodies == b)[0] for b in np.unique(bodies)}
        # The same as compressed rows for the kernel: body b's geoms are rows
        # body_rows[body_start[b]:body_start[b + 1]], in the order above.
        order = np.argsort(bodies, kind="stable")
        counts = np.bincount(np.asarray(bodies, np.int64), minlength=len(body_names))
        self.body_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.body_rows = order.astype(np.int64)
        self._tables = (
            self.body_start, self.body_rows, np.ascontiguousarray(geoms, np.int64),
            np.ascontiguousarray(kinds, np.int32), np.ascontiguousarray(sizes, np.float64),
            np.ascontiguousarray(rbound, np.float64), self.first, self.body_surface,
        )  # fmt: skip

    @property
    def tables(self) -> tuple[np.ndarray, ...]:
        """The table as kernels/surfaces.py `surfaces_of` reads it (after the points)."""
        return self._tables

    def of(self, bodies: np.ndarray, points: np.ndarray, compiled: bool = True) -> np.ndarray:
        """(N,) the surface (index into `names`) each world point of `points` (N, 3) lies
        on: the nearest of its body's geoms, a box's face by the point's place in it; the
        body's own name where it has no geom; -1 for a body that is no support. By the
        compiled kernel, or with `compiled` false by `of_reference`."""
        if not compiled:
            return self.of_reference(bodies, points)
        out: np.ndarray = kernel("surfaces", "surfaces_of")(
            np.ascontiguousarray(bodies, np.int64), np.ascontiguousarray(points, np.float64),
            *self._tables, self.xpos, self.xmat,
        )  # fmt: skip
        return out

    def face_normals(self, surfaces: np.ndarray) -> np.ndarray:
        """(N, 3) the world outward normal of each surface of `surfaces` that is a box's
        face, as its geom stands now; NaN for any other surface (a cylinder, a cloth) or
        none (-1)."""
        out = np.full((len(surfaces), 3), np.nan)
        box = np.nonzero(self.kinds == BOX)[0]
        for row in box:
            face = surfaces - self.first[row]
            on = (face >= 0) & (face < len(_FACES)) & (surfaces >= 0)
            if on.any():
                frame = self.xmat[self.geoms[row]].reshape(3, 3)
                axis = face[on] % 3
                sign = np.where(face[on] < 3, 1.0, -1.0)
                out[on] = frame[:, axis].T * sign[:, None]
        return out

    def face_box(self, surface: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
        """The box whose face `surface` is, as its geom stands now: its centre (3,), frame
        (3, 3, columns its axes), half sizes (3,) and its first surface (its `+x` face, the
        faces in `_FACES` order from there); None where `surface` is no box's face."""
        for row in np.nonzero(self.kinds == BOX)[0]:
            face = surface - int(self.first[row])
            if surface >= 0 and 0 <= face < len(_FACES):
                geom = self.geoms[row]
                frame = self.xmat[geom].reshape(3, 3).copy()
                return self.xpos[geom].copy(), frame, self.sizes[row].copy(), int(self.first[row])
        return None

    def of_reference(self, bodies: np.ndarray, points: np.ndarray) -> np.ndarray:
        """`of` in numpy: kernels/surfaces.py's reference."""
        out = np.full(len(points), -1, dtype=np.int64)
        for body in np.unique(bodies):
            at = np.nonzero(bodies == body)[0]
            rows = self.rows.get(int(body))
            if rows is None:
                if 0 <= body < len(self.body_surface):
                    out[at] = self.body_surface[int(body)]
                continue
            g = self.geoms[rows]
            frames = self.xmat[g].reshape(-1, 3, 3)
            rel = points[at, None, :] - self.xpos[g][None]  # (n, G, 3)
            local = np.matmul(rel[:, :, None, :], frames[None])[:, :, 0, :]  # R^T (p - c)
            best = np.zeros(len(at), dtype=np.int64)  # a body of one geom: that one
            if len(rows) > 1:
                best = np.argmin(
                    _gaps(self.kinds[rows], self.sizes[rows], self.rbound[rows], local), axis=1
                )
            row = rows[best]
            out[at] = self.first[row]
            box = self.kinds[row] == BOX
            if box.any():
                p = local[np.arange(len(at)), best][box] / self.sizes[row[box]]
                axis = np.argmax(np.abs(p), axis=1)
                negative = p[np.arange(len(p)), axis] < 0.0
                out[at[box]] += axis + np.where(negative, 3, 0)
        return out


def _gaps(kinds: np.ndarray, sizes: np.ndarray, rbound: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(n, G) how far each local point `p` (n, G, 3) lies from its geom's surface (either
    side), for the geoms' `kinds`, `sizes` (G, 3) and bounding radii (G,)."""
    r, half = sizes[:, 0], sizes[:, 1]
    norm = np.sqrt((p * p).sum(axis=-1))
    gap = np.abs(norm - rbound)  # a kind whose shape is not known: its bounding sphere
    present = set(kinds.tolist())
    if PLANE in present:
        gap = np.where(kinds == PLANE, np.abs(p[..., 2]), gap)
    if SPHERE in present:
        gap = np.where(kinds == SPHERE, np.abs(norm - r), gap)
    if CAPSULE in present:
        off = p.copy()
        off[..., 2] -= np.clip(p[..., 2], -half, half)
        gap = np.where(kinds == CAPSULE, np.abs(np.sqrt((off * off).sum(axis=-1)) - r), gap)
    if CYLINDER in present:
        radial = np.hypot(p[..., 0], p[..., 1]) - r
        axial = np.abs(p[..., 2]) - half
        corner = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
        inside = np.abs(np.maximum(radial, axial))
        cylinder = np.where((radial > 0.0) & (axial > 0.0), corner, inside)
        gap = np.where(kinds == CYLINDER, cylinder, gap)
    if BOX in present:
        d = np.abs(p) - sizes
        outside = np.sqrt((np.maximum(d, 0.0) ** 2).sum(axis=-1))
        gap = np.where(kinds == BOX, np.where(outside > 0.0, outside, -d.max(axis=-1)), gap)
    if ELLIPSOID in present:
        scaled = np.sqrt(((p / np.maximum(sizes, 1e-12)) ** 2).sum(axis=-1))
        gap = np.where(kinds == ELLIPSOID, np.abs(scaled - 1.0) * sizes.min(axis=-1), gap)
    return gap
