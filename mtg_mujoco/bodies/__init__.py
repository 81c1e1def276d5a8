"""Robot bodies as plug-ins, one module each (point, unicycle, quadrotor), registered by name in
`mtg_mujoco.registry.BODIES`; what a body is and how it is written is in `base`."""
