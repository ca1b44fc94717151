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


def _points_about(table: SurfaceTable, rng: np.random.Generator, n: int) -> tuple:
    """`n` random points about the table's geoms (within twice their size, a few
    centimetres at least), each on a random support body of the table or none."""
    g = rng.integers(0, len(table.geoms), n)
    centre = table.xpos[table.geoms[g]]
    spread = np.maximum(np.minimum(table.sizes[g], 1.0), 0.03) * 2.0
    points = centre + rng.uniform(-1.0, 1.0, (n, 3)) * spread
    bodies = np.where(rng.random(n) < 0.8, table.bodies[g], rng.integers(-1, 12, n))
    own = np.flatnonzero(table.body_surface >= 0)  # bodies without geoms: a cloth's nodes
    if len(own):
        bodies = np.where(rng.random(n) < 0.1, rng.choice(own, n), bodies)
    return bodies.astype(np.int64), points


def test_compiled_lookup_equals_numpy_on_random_points() -> None:
    """kernels/surfaces.py against `SurfaceTable.of_reference`, on 3000 random points about
    the geoms of the table above and of the supports of the bridge (boards and posts), the
    steps, the 60° ramp, the grass and the hammock (a cloth's nodes have no geoms): the same
    surface for every point."""
    from skitter.config.load import load_run
    from skitter.simulation import Simulation

    rng = np.random.default_rng(3)
    tables = [_table()]
    for scene in ("bridge", "steps", "slope60", "grass", "hammock"):
        sim = Simulation(load_run(scene, overrides={"sim.settle_seconds": 0.0}))
        tables.append(sim.backend._surfaces)
    faces = set()
    for table in tables:
        bodies, points = _points_about(table, rng, 500)
        got = table.of(bodies, points)
        want = table.of_reference(bodies, points)
        np.testing.assert_array_equal(got, want)
        faces |= {table.names[k] for k in got if k >= 0}
    assert len(faces) > 40  # every kind of surface met: faces, planes, cylinders, cloth


def test_a_box_face_gives_its_outward_normal_and_its_box() -> None:
    table = _table()
    turn = axis_angle_matrices(np.array([[0.0, 0.0, 1.0]]), np.array([np.pi / 6]))[0]
    wall = np.array([1.0, 0.0, 0.5])
    faces = {name: k for k, name in enumerate(table.names)}
    surfaces = np.array([
        faces["wall:+x"], faces["wall:-y"], faces["wall:+z"], faces["board0:-z"],
        faces["pole"], faces["ground"], -1,
    ])  # fmt: skip
    normals = table.face_normals(surfaces)
    np.testing.assert_allclose(normals[0], turn[:, 0], atol=1e-12)
    np.testing.assert_allclose(normals[1], -turn[:, 1], atol=1e-12)
    np.testing.assert_allclose(normals[2], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(normals[3], [0.0, 0.0, -1.0], atol=1e-12)
    assert np.isnan(normals[4:]).all()  # a cylinder, a plane, no surface: no face
    found = table.face_box(faces["wall:-y"])
    assert found is not None
    centre, frame, size, first = found
    np.testing.assert_allclose(centre, wall, atol=1e-12)
    np.testing.assert_allclose(frame, turn, atol=1e-12)
    np.testing.assert_allclose(size, [0.1, 0.4, 0.5], atol=1e-12)
    assert table.names[first] == "wall:+x"
    assert table.face_box(faces["pole"]) is None and table.face_box(-1) is None
