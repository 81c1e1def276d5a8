"""The method's pure numerics: grid and bases, the field, the model, the target, SMC, metrics.

Nothing here imports MuJoCo, reads files or knows of scenarios; arrays have documented shapes.
"""
