"""Which surface a foothold lies on (backend/surfaces.py): a box's faces in its own axes,
the nearest of a body's several geoms, a body without geoms by its label."""

from __future__ import annotations

import numpy as np

from skitter.backend.surfaces import BOX, CYLINDER, PLANE, SurfaceTable
from skitter.geometry import axis_angle_matrices


def _table() -> SurfaceTable:
    # The world (body 0): a ground plane, a wall box turned 30° about z, a cylinder pole;
    # body 1: a board; body 2: a cloth node (no geom of its own).
    turn = axis_angle_matrices(np.array([[0.0, 0.0, 1.0]]), np.array([np.pi / 6]))[0]
    xpos = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.5], [-1.0, 0.0, 0.3], [0.0, 2.0, 0.4]])
    xmat = np.stack([np.eye(3), turn, np.eye(3), np.eye(3)]).reshape(4, 9)
    sizes = np.array([[5.0, 5.0, 0.1], [0.1, 0.4, 0.5], [0.05, 0.3, 0.0], [0.2, 0.1, 0.01]])
    return SurfaceTable(
        np.arange(4), np.array([PLANE, BOX, CYLINDER, BOX]), np.array([0, 0, 0, 1]), sizes,
        np.ones(4), ["ground", "wall", "pole", ""], ["world", "board0", "hammock"], xpos, xmat,
    )  # fmt: skip


def test_each_point_names_the_surface_it_lies_on() -> None:
    table = _table()
    turn = axis_angle_matrices(np.array([[0.0, 0.0, 1.0]]), np.array([np.pi / 6]))[0]
    wall = np.array([1.0, 0.0, 0.5])
    points = np.array([
        [3.0, -2.0, 0.0],  # the ground, far from everything else
        wall + turn @ [0.1, 0.1, 0.2],  # the wall's +x face (its own x)
        wall + turn @ [0.05, 0.0, 0.5],  # its top
        wall + turn @ [-0.1, -0.3, -0.1],  # its -x face
        [-1.0, 0.05, 0.4],  # the pole's flank
        [0.1, 2.0, 0.41],  # the board's top
        [0.0, 0.0, 0.0],  # a cloth node
        [0.0, 0.0, 0.0],  # a body that is no support
    ])  # fmt: skip
    bodies = np.array([0, 0, 0, 0, 0, 1, 2, 7])
    names = [table.names[k] if k >= 0 else None for k in table.of(bodies, points)]
    assert names == [
        "ground", "wall:+x", "wall:+z", "wall:-x", "pole", "board0:+z", "hammock", None,
    ]  # fmt: skip
