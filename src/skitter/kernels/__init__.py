"""Compiled kernels (numba) for the controller's hot loops.

Each kernel mirrors a numpy reference kept next to its caller, and the tests hold the two
equal. Kernels are loaded, and compiled or read from numba's cache, at first use.
"""
