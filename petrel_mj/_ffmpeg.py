"""mediapy with a real ffmpeg: after ``import petrel_mj``, ``mediapy.write_video`` works.

mediapy runs the ``ffmpeg`` it finds on PATH, and many machines have none; the project
depends on the ``imageio-ffmpeg`` package, which ships an ffmpeg binary. Importing
``petrel_mj`` points mediapy at that binary (``mediapy.set_ffmpeg``) unless an ``ffmpeg``
is on PATH, without importing mediapy itself (it imports matplotlib.pyplot, about 0.8 s):
if mediapy is not imported yet, it is configured the moment it is.
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import shutil
import sys


def configure(mediapy) -> str | None:
    """Point ``mediapy`` at imageio-ffmpeg's ffmpeg unless one is on PATH; the path set."""
    if shutil.which("ffmpeg") is not None:
        return None
    try:
        import imageio_ffmpeg
    except ImportError:  # pragma: no cover - a dependency of the project
        return None
    path = imageio_ffmpeg.get_ffmpeg_exe()
    mediapy.set_ffmpeg(path)
    return path


class _ConfigureOnImport(importlib.abc.MetaPathFinder):
    """Finds nothing itself; wraps mediapy's own loader so that :func:`configure` runs as
    soon as mediapy has been executed (once, then it steps aside)."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != "mediapy":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        spec.loader = _Loader(spec.loader)
        return spec


class _Loader(importlib.abc.Loader):
    def __init__(self, loader):
        self.loader = loader

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module):
        self.loader.exec_module(module)
        configure(module)


def install() -> None:
    """Configure mediapy now if it is imported, else when it is."""
    if "mediapy" in sys.modules:
        configure(sys.modules["mediapy"])
    elif not any(isinstance(f, _ConfigureOnImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _ConfigureOnImport())
