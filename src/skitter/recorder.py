"""Per-tick recording of a run, grown in chunks; trimmed to what was recorded when it ends."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from skitter.backend.interface import DynamicState
from skitter.controller import Tick
from skitter.kernels import RECORD_KINDS, ROW_FIELDS, kernel

if TYPE_CHECKING:
    from skitter.simulation import Simulation

__all__ = ["Recorder"]


# Field name -> (shape per tick, given legs L, supports S, joints J (the most of any leg),
# appendage joints A, trunk segments B, creature bodies P, moving scene bodies M and cloth
# nodes N; dtype). The whole poses (for exporters) are single precision: a micrometre at
# 10 m.
def _fields(
    legs: int,
    supports: int,
    joints: int = 0,
    appendage_joints: int = 0,
    segments: int = 1,
    parts: int = 0,
    scenery: int = 0,
    cloth_nodes: int = 0,
) -> dict[str, tuple[tuple[int, ...], type]]:
    return {
        "t": ((), float),
        "body_pos": ((3,), float),
        "body_quat": ((4,), float),
        "kin_body_pos": ((3,), float),
        "foot_pos": ((legs, 3), float),
        "kin_foot_pos": ((legs, 3), float),
        "foot_attached": ((legs,), bool),
        # The surface under each planted foot (an index into `surface_names`), -1 elsewhere.
        "foot_surface": ((legs,), np.int16),
        "anchor_pos": ((legs, 3), float),
        "support_pos": ((supports, 3), float),
        "momentum": ((3,), float),
        "root_force": ((3,), float),
        "grip_torque": ((3,), float),
        "walking": ((), bool),
        "command": ((3,), float),
        "kin_forward": ((3,), float),
        "kin_q": ((legs, joints), float),
        "q": ((legs, joints), float),
        "appendage_q": ((appendage_joints,), float),
        "trunk_pos": ((segments, 3), float),
        "part_pos": ((parts, 3), np.float32),
        "part_quat": ((parts, 4), np.float32),
        "kin_part_pos": ((parts, 3), np.float32),
        "kin_part_quat": ((parts, 4), np.float32),
        "support_quat": ((supports, 4), np.float32),
        "scenery_pos": ((scenery, 3), np.float32),
        "scenery_quat": ((scenery, 4), np.float32),
        "cloth_pos": ((cloth_nodes, 3), np.float32),
    }


def _stacked(
    fields: dict[str, tuple[tuple[int, ...], type]],
) -> tuple[dict[str, tuple[int, int, int]], tuple[int, ...]]:
    """Where each field lies in the stacks of its dtype (kernels/__init__.py
    `RECORD_KINDS`, each tick's row one line of each): {name: (stack, first column,
    columns)}, and each stack's width. One array a dtype, so the compiled call that writes
    a row is handed four, not one a field (each costs it a tenth of a µs or more)."""
    kinds = [np.dtype(kind) for kind in RECORD_KINDS]
    widths = [0] * len(kinds)
    places: dict[str, tuple[int, int, int]] = {}
    for name, (shape, dtype) in fields.items():
        kind = kinds.index(np.dtype(dtype))
        width = int(np.prod(shape, dtype=np.int64))
        places[name] = (kind, widths[kind], width)
        widths[kind] += width
    return places, tuple(widths)


# The whole poses, recorded for exporters (`Recorder.observe`).
_POSES = (
    "part_pos",
    "part_quat",
    "kin_part_pos",
    "kin_part_quat",
    "support_quat",
    "scenery_pos",
    "scenery_quat",
    "cloth_pos",
)


_FIRST_CHUNK = 1024  # ticks; the record doubles when full, so long runs cost what they use


class Recorder:
    """Per-tick arrays that grow as the run goes (doubling), so a run's memory is what it
    has recorded, not what it might.

    Given the engine's `tables` (`World.record_tables`, then the creature's
    `Backend.momentum_tables`), each tick's row is written in one compiled call
    (kernels/record.py); without, by `add` in numpy, its reference."""

    def __init__(
        self,
        ticks: int,
        legs: int,
        supports: int,
        joints: int = 0,
        appendage_joints: int = 0,
        segments: int = 1,
        parts: int = 0,
        scenery: int = 0,
        cloth_nodes: int = 0,
        tables: tuple[np.ndarray | int, ...] | None = None,
    ) -> None:
        self.n = 0
        self._fields = _fields(
            legs, supports, joints, appendage_joints, segments, parts, scenery, cloth_nodes
        )
        self._places, self._widths = _stacked(self._fields)
        # Each field's first column in its stack and its width, in ROW_FIELDS' order, for
        # the kernel.
        self._at = np.array([self._places[name][1:] for name in ROW_FIELDS], dtype=np.int64)
        self._stacks: tuple[np.ndarray, ...] = ()  # (capacity, width) of each RECORD_KINDS
        self._rows: dict[str, np.ndarray] = {}  # field name -> (capacity, *shape): a view
        self._tables = tables or ()
        self._write_row = kernel("record", "record_row") if tables is not None else None
        self._allocate(min(max(ticks, 1), _FIRST_CHUNK) + 1)

    @staticmethod
    def bytes_per_tick(
        legs: int,
        supports: int,
        joints: int = 0,
        appendage_joints: int = 0,
        segments: int = 1,
        parts: int = 0,
        scenery: int = 0,
        cloth_nodes: int = 0,
    ) -> int:
        """Memory one recorded tick takes, for budgeting a run up front."""
        fields = _fields(
            legs, supports, joints, appendage_joints, segments, parts, scenery, cloth_nodes
        )
        return sum(
            int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize
            for shape, dtype in fields.values()
        )

    def _allocate(self, capacity: int) -> None:
        """Room for `capacity` rows: each dtype's stack, what it held copied, and every
        field's rows a view of its columns."""
        stacks: tuple[np.ndarray, ...] = tuple(
            np.zeros((capacity, width), dtype=kind)
            for kind, width in zip(RECORD_KINDS, self._widths, strict=True)
        )
        if self.n:
            for grown, held in zip(stacks, self._stacks, strict=True):
                grown[: self.n + 1] = held[: self.n + 1]
        self._stacks = stacks
        for name, (shape, _) in self._fields.items():
            kind, first, width = self._places[name]
            view = stacks[kind][:, first : first + width].reshape(capacity, *shape)
            assert np.shares_memory(view, stacks[kind]) or not view.size  # a view, not a copy
            self._rows[name] = view
        self.capacity = capacity

    def observe(self, sim: Simulation, state: DynamicState, tick: Tick, walking: bool) -> None:
        """Record a control tick of the creature ticking (`Simulation.ticking`): a
        `Simulation.hooks.after_tick` hook. Every body's pose is recorded, and its
        kinematic copy's as the kinematic model stands (the engine's copy is not posed for
        it: it is only seen).

        The row is written in one compiled call where the recorder has the engine's
        tables, the part poses with it (the appendage and trunk copies' after), else by
        `add`, the part poses first, in the row it fills."""
        w = sim.ticking
        r, i = self._rows, self.n
        controller = w.controller
        if self._write_row is not None:
            if i + 1 >= self.capacity:  # momentum keeps one row more than the ticks
                self._allocate(2 * self.capacity)
            self._write_row(
                *self._stacks, self._at, i, state.time, walking, state.root_pos, state.root_quat,
                state.foot_pos, state.support_pos, state.joint_q, state.segment_pos,
                tick.kin_root_pos, tick.kin_root_rot, tick.kin_feet, tick.planted,
                tick.anchors, tick.surface, tick.root_force, tick.grip_torque, tick.command,
                tick.kin_q, tick.appendage_q, *self._tables, controller.record_inputs(),
            )  # fmt: skip
            if controller.has_copies and r["part_pos"].size:
                controller.record_copies(r["kin_part_pos"][i], r["kin_part_quat"][i])
            self.n += 1
            return
        if r["part_pos"].size:
            controller.record_poses(
                r["part_pos"][i], r["part_quat"][i], r["kin_part_pos"][i], r["kin_part_quat"][i]
            )
        world = sim.backend
        if r["support_quat"].size:
            r["support_quat"][i] = world.support_quats()
        if r["scenery_pos"].size:
            r["scenery_pos"][i], r["scenery_quat"][i] = world.scenery_poses()
        if r["cloth_pos"].size:
            r["cloth_pos"][i] = world.cloth_nodes()
        self.add(state, tick, w.backend.creature_momentum(), walking)

    def add(self, state: DynamicState, tick: Tick, momentum: np.ndarray, walking: bool) -> None:
        i = self.n
        if i + 1 >= self.capacity:  # momentum keeps one row more than the ticks
            self._allocate(2 * self.capacity)
        r = self._rows
        r["t"][i] = state.time
        r["body_pos"][i] = state.root_pos
        r["body_quat"][i] = state.root_quat
        r["kin_body_pos"][i] = tick.kin_root_pos
        r["foot_pos"][i] = state.foot_pos
        r["kin_foot_pos"][i] = tick.kin_feet
        r["foot_attached"][i] = tick.planted
        r["foot_surface"][i] = tick.surface
        r["anchor_pos"][i] = tick.anchors
        r["support_pos"][i] = state.support_pos
        r["momentum"][i] = momentum
        r["root_force"][i] = tick.root_force
        r["grip_torque"][i] = tick.grip_torque
        r["walking"][i] = walking
        r["command"][i] = tick.command
        r["kin_forward"][i] = tick.kin_root_rot[:, 0]
        if r["kin_q"].size:
            r["kin_q"][i] = tick.kin_q
            r["q"][i] = state.joint_q
        if r["appendage_q"].size:
            r["appendage_q"][i] = tick.appendage_q
        r["trunk_pos"][i, 0] = state.root_pos
        if r["trunk_pos"].shape[1] > 1:
            r["trunk_pos"][i, 1:] = state.segment_pos
        self.n += 1

    def arrays(
        self, final_momentum: np.ndarray, mass: float, gravity: np.ndarray, dt: float
    ) -> dict[str, np.ndarray]:
        """The recorded arrays. `support_force` is what the supports delivered over each
        control period: by Newton, the creature's momentum change minus gravity and the body
        force, which are the only other external forces on it. Sampling the contact and
        constraint forces once per tick instead would be biased, since they swing within a
        period after each new set of joint targets."""
        n = self.n
        names = [
            "t",
            "body_pos",
            "body_quat",
            "kin_body_pos",
            "foot_pos",
            "kin_foot_pos",
            "foot_attached",
            "foot_surface",
            "anchor_pos",
            "support_pos",
            "root_force",
            "grip_torque",
            "walking",
            "command",
            "kin_forward",
            "kin_q",
            "q",
            "appendage_q",
            "trunk_pos",
            *_POSES,
        ]
        out = {k: self._rows[k][:n].copy() for k in names}
        momentum = self._rows["momentum"][: n + 1].copy()
        momentum[n] = final_momentum
        out["support_force"] = np.diff(momentum, axis=0) / dt - mass * gravity - out["root_force"]
        return out
