"""Where the model files (``mjcf/``) are, installed or in a source checkout."""
from __future__ import annotations

import importlib.resources
from pathlib import Path


def mjcf_dir() -> Path:
    """The directory holding petrel.xml, scene.xml and petrel.yaml."""
    try:
        path = Path(str(importlib.resources.files("petrel_mj.mjcf")))
        if (path / "petrel.xml").is_file():
            return path
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parent.parent / "mjcf"  # source checkout


def mjcf_path(name: str) -> Path:
    return mjcf_dir() / name
