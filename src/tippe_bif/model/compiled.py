"""CasADi Functions compiled to C once and kept on disk, keyed by a hash of their generated source.

Compiling the averaged field takes seconds; a disk cache makes that a one-time cost per machine and version of
the expressions.  The cache folder is $TIPPE_BIF_CACHE if set, else $XDG_CACHE_HOME/tippe_bif, else
~/.cache/tippe_bif.  Libraries are written under a temporary name and renamed into place, so concurrent processes
never load a half-written file.  Where no C compiler works (or the folder is not writable) `compiled_function`
returns None and callers use CasADi's virtual machine, which gives the same numbers, slower.

The code is compiled with plain -O2 (no fast-math, no FMA contraction on the default target), so NaN marks
undefined points and every operation rounds as in the virtual machine.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

COMPILER_FLAGS = ("-O2", "-fPIC", "-shared")


def cache_folder() -> Path:
    env = os.environ.get("TIPPE_BIF_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tippe_bif"


def _compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def _build(compiler: str, source: Path, folder: Path, library: Path) -> bool:
    """Compile `source` into `library` (written under a temporary name, then renamed); False on any failure."""
    partial: str | None = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, partial = tempfile.mkstemp(suffix=".so.partial", dir=folder)
        os.close(fd)
        subprocess.run(
            [compiler, *COMPILER_FLAGS, "-o", partial, str(source), "-lm"], check=True, capture_output=True, timeout=600
        )
        os.replace(partial, library)
        return True
    except (OSError, subprocess.SubprocessError):
        if partial is not None and os.path.exists(partial):
            os.unlink(partial)
        return False


def compiled_function(fn: ca.Function) -> ca.Function | None:
    """`fn` compiled to a shared library (from the disk cache when there), or None where that is not possible."""
    compiler = _compiler()
    if compiler is None:
        return None
    name = fn.name()
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        source = Path(tmp, f"{name}.c").read_bytes()
        key = hashlib.sha256(
            source + " ".join((compiler, *COMPILER_FLAGS, ca.CasadiMeta.version())).encode()
        ).hexdigest()[:20]
        folder = cache_folder()
        library = folder / f"{name}_{key}.so"
        if not library.exists() and not _build(compiler, Path(tmp, f"{name}.c"), folder, library):
            return None
    try:
        return ca.external(name, str(library))
    except RuntimeError:  # a damaged cache entry: the virtual machine still gives the right numbers
        return None
