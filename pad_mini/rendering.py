"""Headless MuJoCo rendering: choose ``MUJOCO_GL`` before mujoco is imported.

Order: the user's ``MUJOCO_GL`` if set, else EGL, else OSMesa. Each backend is
probed in a subprocess (a failed GL backend cannot be unloaded from a running
process) by rendering one frame of a tiny MuJoCo scene; the first that renders
a non-blank frame is kept.
"""
from __future__ import annotations

import os
import subprocess
import sys

_PROBE = r"""
import mujoco, numpy as np
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><light pos="0 0 3"/>'
    '<geom type="box" size=".2 .2 .2" rgba="1 0 0 1"/></worldbody></mujoco>')
d = mujoco.MjData(m); mujoco.mj_forward(m, d)
r = mujoco.Renderer(m, 32, 32); r.update_scene(d); f = r.render()
assert f.std() > 0, 'blank frame'
print('ok')
"""

_HELP = (
    "No headless OpenGL backend could render a MuJoCo frame (tried: {tried}).\n"
    "Install one of them and retry:\n"
    "  EGL:    sudo apt-get install libegl1 libgl1-mesa-dri   (Mesa's EGL drivers), then MUJOCO_GL=egl\n"
    "  OSMesa: sudo apt-get install libosmesa6                  then MUJOCO_GL=osmesa\n"
    "Errors:\n{errors}"
)

_CHOSEN: str | None = None


def _probe(backend: str) -> tuple[bool, str]:
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return False, "timed out"
    ok = out.returncode == 0 and "ok" in out.stdout
    return ok, (out.stderr.strip().splitlines() or ["?"])[-1]


def setup_headless_gl() -> str:
    """Set ``MUJOCO_GL`` (and ``PYOPENGL_PLATFORM``) to a backend that renders; return it.

    Must run before ``mujoco`` is imported; ``pad_mini`` calls it on import.
    Raises ``RuntimeError`` naming the system packages to install if none works.
    """
    global _CHOSEN
    if _CHOSEN is not None:
        return _CHOSEN
    user = os.environ.get("MUJOCO_GL")
    candidates = [user] if user else ["egl", "osmesa"]
    errors = []
    for backend in candidates:
        ok, err = _probe(backend)
        if ok:
            os.environ["MUJOCO_GL"] = backend
            os.environ["PYOPENGL_PLATFORM"] = backend
            _CHOSEN = backend
            return backend
        errors.append(f"  {backend}: {err}")
    raise RuntimeError(_HELP.format(tried=", ".join(candidates), errors="\n".join(errors)))


def is_blank(frame) -> bool:
    """A frame is blank when all its pixels are equal (nothing was drawn)."""
    return float(frame.std()) == 0.0
