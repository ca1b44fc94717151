"""Leg state: what each leg is doing (`LegMode`) and its per-leg quantities, as arrays over legs.

A structure of arrays, so every step of a tick works on all legs at once. The arrays are
stacked by kind (`LegState.vectors`, `scalars`, `ints`, `flags`), each field a view of its
row, so that the rigid tick's kernel takes three arrays where it took thirteen
(kernels/tick.py); assigning a field writes into its row.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from skitter.kernels import LEG_FLAGS, LEG_INTS, LEG_SCALARS, LEG_VECTORS

__all__ = ["HANGING", "PLANTED", "SEARCH", "SWING", "LegMode", "LegState"]


class LegMode(IntEnum):
    """Every state a leg can be in. Stance is PLANTED or HANGING; a leg in the air is SWING
    or SEARCH."""

    PLANTED = 0  # stance on an anchor: a point on a support, held there by a constraint
    HANGING = 1  # stance without an anchor: its search found nothing, so the foot is held
    # still in the body's frame (`LegState.hold_rel`) until its next swing
    SWING = 2  # on the upper arc of its ellipse, from lift-off toward its foothold
    SEARCH = 3  # its swing ended above the support: reaching down along -up to touch it


# The modes as plain ints, for the hot loop: reading an enum member goes through its
# metaclass, about a microsecond each time.
PLANTED, HANGING, SWING, SEARCH = (int(m) for m in LegMode)

# The stacks: their rows' fields, dtype and each row's shape after the legs' axis.
_STACKS = (
    (LEG_VECTORS, np.float64, (3,)),
    (LEG_SCALARS, np.float64, ()),
    (LEG_INTS, np.int64, ()),
    (LEG_FLAGS, np.bool_, ()),
)
_STACKED = frozenset(name for names, _, _ in _STACKS for name in names)


@dataclass
class LegState:
    """Per-leg state, each field an array over legs (first axis L). Body frame where noted."""

    mode: np.ndarray  # (L,) LegMode values
    feet: np.ndarray  # (L, 3) world: the foot targets of the last tick
    # Last point known to lie outside every support (lift-off, then each free move).
    free_feet: np.ndarray  # (L, 3) world
    anchor_body: np.ndarray  # (L,) int: the support body a planted foot holds
    anchor_local: np.ndarray  # (L, 3) the planted point in that body's frame
    hold_rel: np.ndarray  # (L, 3) body frame: where a HANGING foot is held
    # The ellipse, laid by the command: its long axis (stride) and direction (body frame).
    stride: np.ndarray  # (L,)
    direction: np.ndarray  # (L, 3)
    swing_start: np.ndarray  # (L,) gait cycles at the last lift-off
    liftoff_offset: np.ndarray  # (L, 3) body frame: lift-off point minus the arc's start
    touch_adjust: np.ndarray  # (L, 3) world: the found foothold minus the nominal swing end
    # The last foothold search (world point, body): a swing ending on it plants there.
    hold_found: np.ndarray  # (L,) bool
    hold_point: np.ndarray  # (L, 3) world
    hold_body: np.ndarray  # (L,) int
    # The last foothold was found by distance (a thread, a blade), so the next search
    # starts there rather than with rays that will miss.
    held_by_distance: np.ndarray  # (L,) bool
    search_left: np.ndarray  # (L,) how much further a SEARCH foot may reach down
    missed: np.ndarray  # (L,) int: searches that ended HANGING
    # The surface a foot last touched down on (an index into `Backend.surface_names`).
    surface: np.ndarray  # (L,) int, -1 before it has
    n_legs: int = field(init=False)

    def __post_init__(self) -> None:
        self.n_legs = len(self.mode)
        stacks = []
        for names, dtype, row_shape in _STACKS:
            stack = np.empty((len(names), self.n_legs, *row_shape), dtype)
            for row, name in zip(stack, names, strict=True):
                row[...] = getattr(self, name)
                object.__setattr__(self, name, row)
            stacks.append(stack)
        self.vectors: np.ndarray = stacks[0]  # (rows of LEG_VECTORS, L, 3)
        self.scalars: np.ndarray = stacks[1]  # (rows of LEG_SCALARS, L)
        self.ints: np.ndarray = stacks[2]  # (rows of LEG_INTS, L)
        self.flags: np.ndarray = stacks[3]  # (rows of LEG_FLAGS, L)
        self.stacks = (self.vectors, self.scalars, self.ints, self.flags)

    def __setattr__(self, name: str, value: object) -> None:
        # A stacked field is written into its row: rebound, the kernel would not see it.
        if name in _STACKED and "flags" in self.__dict__:
            getattr(self, name)[...] = value
        else:
            object.__setattr__(self, name, value)

    @classmethod
    def standing(cls, n_legs: int) -> LegState:
        """All legs in stance with no anchor yet: the state before placement."""
        L = n_legs
        return cls(
            mode=np.full(L, HANGING),
            feet=np.zeros((L, 3)),
            free_feet=np.zeros((L, 3)),
            anchor_body=np.zeros(L, dtype=int),
            anchor_local=np.zeros((L, 3)),
            hold_rel=np.zeros((L, 3)),
            stride=np.zeros(L),
            direction=np.tile([1.0, 0.0, 0.0], (L, 1)),
            swing_start=np.zeros(L),
            liftoff_offset=np.zeros((L, 3)),
            touch_adjust=np.zeros((L, 3)),
            hold_found=np.zeros(L, dtype=bool),
            hold_point=np.zeros((L, 3)),
            hold_body=np.zeros(L, dtype=int),
            held_by_distance=np.zeros(L, dtype=bool),
            search_left=np.zeros(L),
            missed=np.zeros(L, dtype=int),
            surface=np.full(L, -1, dtype=int),
        )

    @property
    def planted(self) -> np.ndarray:
        """(L,) bool: on a foothold."""
        return self.mode == PLANTED

    @property
    def hanging(self) -> np.ndarray:
        return self.mode == HANGING

    @property
    def stance(self) -> np.ndarray:
        """(L,) bool: down (PLANTED or HANGING), on the flat half of the ellipse."""
        return self.mode <= HANGING

    @property
    def swinging(self) -> np.ndarray:
        return self.mode == SWING

    @property
    def airborne(self) -> np.ndarray:
        """(L,) bool: SWING or SEARCH."""
        return self.mode >= SWING
