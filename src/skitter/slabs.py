"""Arrays as views of one flat array: a compiled call writes the flat array in place, and
its readers hold views made once (a kernel's returned array is boxed anew at every call)."""

from __future__ import annotations

import numpy as np

__all__ = ["slab_views"]


def slab_views(shapes: tuple[tuple[int, ...], ...]) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """A zeroed flat array holding arrays of `shapes` one after another, C order, and a view
    of each."""
    sizes = [int(np.prod(shape)) for shape in shapes]
    flat = np.zeros(sum(sizes))
    ends = np.cumsum(sizes)
    views = tuple(
        flat[end - size : end].reshape(shape)
        for shape, size, end in zip(shapes, sizes, ends, strict=True)
    )
    return flat, views
