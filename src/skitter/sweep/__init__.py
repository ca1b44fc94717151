"""`skitter sweep`: many runs of a spec's scenes over the values of its axes, on a local
process pool or on Ray, resumable, with a results table and a plot per axis (runner.py)."""
