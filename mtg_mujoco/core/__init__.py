"""The method's pure numerics: grid and bases, the field, the model, the target, SMC, metrics,
the methods, the safety filter and the bodies' controllers.

Nothing here imports MuJoCo, reads or writes files, or knows the scenario: everything takes
plain parameters (a method its `Context` and its own settings, a filter its `FilterContext`),
and arrays have documented shapes. A plug-in declares its settings with mtg_mujoco.config.
"""
