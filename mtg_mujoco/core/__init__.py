"""The method's pure numerics: grid and bases, the field, the model, the target, SMC, metrics.

Nothing here imports MuJoCo or reads files; arrays have documented shapes. Methods and fields
are built from the scenario's settings (its type is imported for annotations only).
"""
