"""The hybrid controller; it lives in `skitter.control` (one module per idea). Kept so that
`from skitter.controller import HybridController, Tick` goes on working."""

from skitter.control.controller import HybridController, Tick
from skitter.control.legs import LegMode, LegState

__all__ = ["HybridController", "LegMode", "LegState", "Tick"]
