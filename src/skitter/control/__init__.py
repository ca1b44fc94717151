"""The hybrid controller, split by idea: leg state, stepping, swings, landing, drive, placement.

`controller.HybridController` is the facade a simulation drives; the other modules hold one
idea each and share state through `legs.LegState` (one numpy array per quantity, over legs).
"""
