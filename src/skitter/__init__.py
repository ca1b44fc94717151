"""skitter: physics-based arthropod locomotion on supports that move under the creature."""

__version__ = "0.1.0"
__all__ = ["__version__"]
