"""MuJoCo, whatever MUJOCO_GL says: the physics never needs an OpenGL backend.

`mujoco()` imports MuJoCo; if the backend that MUJOCO_GL names cannot load (a bogus value,
OSMesa without its library), MuJoCo is imported with its GL disabled, and the reason is kept so
that asking for a video fails cleanly (exit 3) instead of every command crashing at import.
MuJoCo's own warning messages are kept here (`MESSAGES`, the latest few), not printed nor
written to a MUJOCO_LOG.TXT in the working folder: a run counts them in its warnings (and
refuses to go on from an unstable state).
"""

from __future__ import annotations

import collections
import os
import sys

GL_ERROR: str | None = None  # why the requested GL backend could not be loaded, if it could not
MESSAGES: collections.deque = collections.deque(maxlen=20)  # MuJoCo's latest warning texts


def mujoco():
    global GL_ERROR
    if "mujoco" in sys.modules:
        return sys.modules["mujoco"]
    try:
        import mujoco as mj
    except Exception as e:  # noqa: BLE001 - any failure of the GL part of the import
        GL_ERROR = (f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')} cannot be loaded "
                    f"({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})")
        saved = os.environ.get("MUJOCO_GL")
        os.environ["MUJOCO_GL"] = "disable"
        try:
            import mujoco as mj
        finally:
            if saved is None:
                os.environ.pop("MUJOCO_GL", None)
            else:
                os.environ["MUJOCO_GL"] = saved
    mj.set_mju_user_warning(MESSAGES.append)
    return mj
