"""Choose the offscreen OpenGL backend before MuJoCo is imported.

MuJoCo and dm_control read ``MUJOCO_GL`` when they are imported, and PyOpenGL fixes its
platform (``PYOPENGL_PLATFORM``) on first use, so a fallback from EGL to OSMesa is only
possible before that. If the user has not set ``MUJOCO_GL``, :func:`choose` asks EGL,
through ctypes alone (the way ``mujoco.egl`` will: a device display, then
``eglInitialize``), whether it can start; if not, and libOSMesa is present, it selects
OSMesa. ``MUJOCO_GL=egl`` set by hand gets the same fallback; osmesa or glfw are kept. ``NOTES`` keeps what was tried, for the message the renderer logs.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os

NOTES: list[str] = []
EGL_PLATFORM_DEVICE_EXT = 0x313F


def egl_available() -> tuple[bool, str]:
    """(True, "") if an EGL device display initialises, else (False, why)."""
    name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        lib = ctypes.CDLL(name)
    except OSError as exc:
        return False, f"libEGL not loadable ({exc})"
    lib.eglGetProcAddress.restype = ctypes.c_void_p
    lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query_ptr = lib.eglGetProcAddress(b"eglQueryDevicesEXT")
    display_ptr = lib.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    if not query_ptr or not display_ptr:
        return False, "EGL lacks eglQueryDevicesEXT / eglGetPlatformDisplayEXT"
    query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                             ctypes.POINTER(ctypes.c_int))(query_ptr)
    get_display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p,
                                   ctypes.c_void_p)(display_ptr)
    lib.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int),
                                  ctypes.POINTER(ctypes.c_int)]
    lib.eglTerminate.argtypes = [ctypes.c_void_p]
    devices = (ctypes.c_void_p * 16)()
    count = ctypes.c_int(0)
    if not query(16, devices, ctypes.byref(count)) or count.value == 0:
        return False, "no EGL device"
    major, minor = ctypes.c_int(), ctypes.c_int()
    for device in devices[:count.value]:
        display = get_display(EGL_PLATFORM_DEVICE_EXT, device, None)
        if display and lib.eglInitialize(display, ctypes.byref(major), ctypes.byref(minor)):
            lib.eglTerminate(display)
            return True, ""
    return False, "no EGL device display initialises"


def choose() -> str:
    """Pick the backend (setting MUJOCO_GL and PYOPENGL_PLATFORM); return its name.

    Unset or ``egl``: EGL if it starts, else OSMesa. Any other value is the user's choice.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen not in ("", "egl"):
        return chosen
    if os.environ.get("PYOPENGL_PLATFORM", "egl").lower() != "egl":
        return chosen or "egl"  # PyOpenGL is pinned elsewhere: leave it alone
    ok, why = egl_available()
    if ok:
        os.environ["MUJOCO_GL"] = "egl"
        return "egl"
    NOTES.append(f"egl: {why}")
    if ctypes.util.find_library("OSMesa"):
        os.environ.pop("PYOPENGL_PLATFORM", None)
        os.environ["MUJOCO_GL"] = "osmesa"
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
        return "osmesa"
    NOTES.append("osmesa: libOSMesa not found (install libosmesa6)")
    os.environ["MUJOCO_GL"] = "egl"  # rendering will fail with a clear message; simulation works
    return "egl"
