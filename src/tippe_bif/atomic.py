"""The package's one atomic writer: a file is replaced whole or not at all.

The bytes go to a temporary ``.<name>.tmp-*`` file in the destination folder, are flushed and fsynced, and the
file is `os.replace`d onto its name (atomic on POSIX and on Windows within one volume); then the folder is
fsynced.  A crash leaves the old file or the new one, plus at worst the hidden temporary, which no reader takes
for a result.  The study's results (`tippe_bif.study.io`), the execution layer's unit cache
(`tippe_bif.execution`) and the explorer's pages (`tippe_bif.explorer`) all write this way.  This module imports
nothing of the package.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def fsync_dir(folder: Path) -> None:
    """fsync a folder (its new entries survive a crash); silently nothing where the OS cannot."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write data to path atomically (temp file in the same folder, fsync, os.replace)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        if hasattr(os, "fchmod"):  # mkstemp makes 0600; results are ordinary files (0666 minus the umask)
            os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    fsync_dir(path.parent)
    return path


def write_text_atomic(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write text to path atomically (`write_bytes_atomic` of its encoding)."""
    return write_bytes_atomic(path, text.encode(encoding))
