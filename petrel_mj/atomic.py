"""Write files so that a reader never sees half of one: a temporary file beside the
target, renamed over it only when writing succeeded."""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator


def _final_mode(path: Path) -> int:
    """The replaced file's mode, or what the umask gives a new file (mkstemp makes 0600)."""
    try:
        return path.stat().st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic_path(path, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield the path of a fresh temporary file beside ``path`` (ending in ``suffix``, for
    writers that look at the extension); rename it over ``path`` on success, delete it on
    any failure. Raises OSError if the directory cannot take the file."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=directory)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, _final_mode(path))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", suffix: str = ".tmp", **kwargs):
    """``open`` a temporary file beside ``path``; it replaces ``path`` when the block succeeds."""
    with atomic_path(path, suffix) as tmp:
        with open(tmp, mode, **kwargs) as handle:
            yield handle


def write_text(path, text: str) -> Path:
    with atomic_open(path) as handle:
        handle.write(text)
    return Path(path)
