"""CasADi Functions compiled to C once and kept on disk, keyed by a hash of their generated source.

Compiling the averaged field takes seconds; a disk cache makes that a one-time cost per machine and version of
the expressions.  The cache folder is $TIPPE_BIF_CACHE if set, else $XDG_CACHE_HOME/tippe_bif, else
~/.cache/tippe_bif.  Libraries are written under a temporary name and renamed into place, so concurrent processes
never load a half-written file.  Where no C compiler works (or the folder is not writable) `compiled_function`
returns None and callers use CasADi's virtual machine, which gives the same numbers, slower.

`compiled_function` compiles CasADi's own generated code with plain -O2 (no fast-math, no FMA contraction on the
default target), so NaN marks undefined points and every operation rounds as in the virtual machine.
`pointwise_kernel` writes a Function's instructions as one C loop over many points that the compiler vectorises
(SIMD across points, -O3 with -ffp-contract=off and no -march, so the same IEEE operations in the same order:
bit-identical to the virtual machine and portable across x86-64 machines sharing a cache folder).

Each fallback is logged once per process (logger ``tippe_bif.compiled``): no C compiler, or a Function that does
not fit the kernel scheme, at INFO; a failed build or a damaged cache entry at WARNING.  This module is
acceleration, not model: it lives outside model/ (``tippe_bif.model.compiled`` is a deprecated alias).
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import platform
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

from tippe_bif.logs import log_once

log = logging.getLogger(__name__)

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
    log_once(log, logging.INFO, "no C compiler found ($CC, cc, gcc, clang): CasADi's virtual machine is used (slower)")
    return None


def _build(compiler: str, source: Path, folder: Path, library: Path, flags: tuple[str, ...] = COMPILER_FLAGS) -> bool:
    """Compile `source` into `library` (written under a temporary name, then renamed); False on any failure."""
    partial: str | None = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, partial = tempfile.mkstemp(suffix=".so.partial", dir=folder)
        os.close(fd)
        subprocess.run(
            [compiler, *flags, "-o", partial, str(source), "-lm"], check=True, capture_output=True, timeout=600
        )
        os.replace(partial, library)
        return True
    except (OSError, subprocess.SubprocessError) as exc:
        detail = exc.stderr.decode(errors="replace")[-300:] if isinstance(exc, subprocess.CalledProcessError) else exc
        log_once(log, logging.WARNING, "compiling %s failed, CasADi's virtual machine is used: %s", source.name, detail)
        if partial is not None and os.path.exists(partial):
            os.unlink(partial)
        return False


def compiled_function(fn: ca.Function, companions: tuple[ca.Function, ...] = ()) -> ca.Function | None:
    """`fn` compiled to a shared library (from the disk cache when there), or None where that is not possible.

    companions: Functions compiled into the same library, e.g. ``fn.jacobian()`` (CasADi finds it there by its name
    ``jac_<name>``, so the loaded Function's derivatives run compiled too, as an integrator's Newton iteration needs).
    """
    compiler = _compiler()
    if compiler is None:
        return None
    name = fn.name()
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(fn)
        for other in companions:
            cg.add(other)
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
        log_once(
            log, logging.WARNING, "cannot load %s (damaged cache entry?): CasADi's virtual machine is used", library
        )
        return None


# ---------------------------------------------------------------------------------------------------------------
# Point-wise kernels vectorised across points.
#
# CasADi's generated code evaluates one point per call, so a map over a grid runs the ~750 scalar operations of the
# averaged field point after point and the compiler cannot use SIMD registers.  `pointwise_kernel` writes the
# Function's own instruction list (the same operations in the same order, so bit-identical to the virtual machine)
# as the body of ONE loop over the points, which the compiler vectorises across points.  Calls the compiler cannot
# vectorise (sin, cos) of a point input are computed in a first loop; a Function with any other such call, with
# non-scalar point inputs or outputs, or with an operation not listed below gets None (callers fall back to the map).
# sqrt and fabs vectorise with -fno-math-errno (errno is not read; the results are the same IEEE values);
# -ffp-contract=off forbids fused multiply-adds, which would change the rounding.

KERNEL_FLAGS = ("-O3", "-fno-math-errno", "-ffp-contract=off", "-fno-trapping-math", "-fPIC", "-shared")

_BINARY = {
    ca.OP_ADD: "{0} + {1}",
    ca.OP_SUB: "{0} - {1}",
    ca.OP_MUL: "{0} * {1}",
    ca.OP_DIV: "{0} / {1}",
}
_UNARY = {
    ca.OP_NEG: "-{0}",
    ca.OP_TWICE: "2. * {0}",
    ca.OP_SQ: "{0} * {0}",
    ca.OP_INV: "1. / {0}",
    ca.OP_SQRT: "sqrt({0})",
    ca.OP_FABS: "fabs({0})",
    ca.OP_ASSIGN: "{0}",
    ca.OP_SIGN: "({0} < 0 ? -1. : {0} > 0 ? 1. : {0})",  # CasADi's sign: NaN and -0 kept
}
_HOISTED = {ca.OP_SIN: "sin", ca.OP_COS: "cos"}  # libm calls that block vectorisation: computed in a first loop


def _kernel_source(fn: ca.Function, shared: tuple[int, ...]) -> str | None:
    """C source of `fn` as one loop over n points (see above), or None where `fn` does not fit the scheme."""
    name = fn.name() + "_kernel"
    point_inputs = [i for i in range(fn.n_in()) if i not in shared]
    if any(fn.nnz_in(i) != 1 for i in point_inputs) or any(fn.nnz_out(i) != 1 for i in range(fn.n_out())):
        return None
    holds_input: dict[int, int] = {}  # work variable -> the point input it holds unchanged
    hoisted: list[tuple[str, int]] = []  # (libm function, point input) computed in the first loop
    body: list[str] = []
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        arg = fn.instruction_input(k)
        res = fn.instruction_output(k)
        if op == ca.OP_INPUT:
            i, nz = arg
            body.append(f"w{res[0]} = x{i}[j];" if i in point_inputs else f"w{res[0]} = s{i}_{nz};")
            holds_input[res[0]] = i if i in point_inputs else -1
            continue
        if op == ca.OP_OUTPUT:
            body.append(f"y{res[0]}[j] = w{arg[0]};")
            continue
        if op == ca.OP_CONST:
            expr = repr(float(fn.instruction_constant(k)))
            expr = {"inf": "INFINITY", "-inf": "(-INFINITY)", "nan": "NAN"}.get(expr, expr)
        elif op in _BINARY:
            expr = _BINARY[op].format(f"w{arg[0]}", f"w{arg[1]}")
        elif op in _UNARY:
            expr = _UNARY[op].format(f"w{arg[0]}")
        elif op in _HOISTED and holds_input.get(arg[0], -1) >= 0:
            entry = (_HOISTED[op], holds_input[arg[0]])
            if entry not in hoisted:
                hoisted.append(entry)
            expr = f"h{hoisted.index(entry)}[j]"
        else:
            return None
        body.append(f"w{res[0]} = {expr};")
        holds_input.pop(res[0], None)
    lines = ["#include <math.h>", ""]
    lines.append(
        f"void {name}(long n, const double* const* x, const double* const* s, double* const* y, double* const* h) {{"
    )
    for i in point_inputs:
        lines.append(f"  const double* __restrict x{i} = x[{point_inputs.index(i)}];")
    for i in shared:
        for nz in range(fn.nnz_in(i)):
            lines.append(f"  const double s{i}_{nz} = s[{shared.index(i)}][{nz}];")
    for o in range(fn.n_out()):
        lines.append(f"  double* __restrict y{o} = y[{o}];")
    for m in range(len(hoisted)):
        lines.append(f"  double* __restrict h{m} = h[{m}];")
    for m, (func, i) in enumerate(hoisted):
        lines.append(f"  for (long j = 0; j < n; ++j) h{m}[j] = {func}(x{i}[j]);")
    lines.append("#pragma GCC ivdep")  # the outputs do not alias the inputs: no run-time alias checks, so it vectorises
    lines.append("  for (long j = 0; j < n; ++j) {")
    lines.append("    double " + ", ".join(f"w{w}" for w in range(fn.sz_w())) + ";")
    lines.extend("    " + line for line in body)
    lines.append("  }")
    lines.append("}")
    lines.append(f"int {name}_hoisted(void) {{ return {len(hoisted)}; }}")
    return "\n".join(lines) + "\n"


_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def _pointers(arrays: list[np.ndarray]):
    return (_DOUBLE_P * len(arrays))(*[a.ctypes.data_as(_DOUBLE_P) for a in arrays])


class PointwiseKernel:
    """`fn` evaluated at n points in one C loop: kernel(point_inputs, shared_inputs) -> one array per output.

    point_inputs: one contiguous float64 array of n values per point input (in `fn`'s order without the shared
    ones); shared_inputs: one array per shared input, its nonzeros.  Returns arrays of n values, written into `out`
    (contiguous float64 arrays) when given.
    """

    def __init__(self, library: Path, name: str, n_out: int):
        self._library, self._name = library, name
        self._load(n_out)

    def _load(self, n_out: int) -> None:
        library, name = ctypes.CDLL(str(self._library)), self._name
        self._run = getattr(library, name)
        self._run.restype = None
        self._run.argtypes = [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        count = getattr(library, name + "_hoisted")
        count.restype = ctypes.c_int
        self._n_hoisted = int(count())
        self._n_out = n_out

    def __getstate__(self) -> dict:  # ctypes pointers do not pickle: a worker process loads the library again
        return {"library": self._library, "name": self._name, "n_out": self._n_out}

    def __setstate__(self, state: dict) -> None:
        self._library, self._name = state["library"], state["name"]
        self._load(state["n_out"])

    def __call__(
        self, point_inputs: list[np.ndarray], shared_inputs: list[np.ndarray], out: list[np.ndarray] | None = None
    ) -> list[np.ndarray]:
        inputs = [np.ascontiguousarray(a, dtype=float) for a in point_inputs]
        shared = [np.ascontiguousarray(a, dtype=float) for a in shared_inputs]
        n = inputs[0].size if inputs else 0
        if out is None:
            outputs = [np.empty(n) for _ in range(self._n_out)]
        elif len(out) != self._n_out or any(a.dtype != float or a.size != n or not a.flags.c_contiguous for a in out):
            raise ValueError(f"out must be {self._n_out} contiguous float64 arrays of {n} values")
        else:
            outputs = out
        scratch = [np.empty(n) for _ in range(self._n_hoisted)]
        self._run(n, _pointers(inputs), _pointers(shared), _pointers(outputs), _pointers(scratch))
        return outputs


def pointwise_kernel(fn: ca.Function, shared: tuple[int, ...] = ()) -> Callable | None:
    """`fn` as a C loop over points vectorised by the compiler (disk-cached as `compiled_function`), or None.

    shared: the inputs that are the same at every point (e.g. the parameters).  None where `fn` does not fit the
    scheme of `_kernel_source`, no C compiler works, or the library does not load; callers then use a map.
    """
    compiler = _compiler()
    source = _kernel_source(fn, shared)
    if source is None:
        log_once(log, logging.INFO, "%s does not fit the vectorised kernel: evaluated by a CasADi map", fn.name())
    if compiler is None or source is None:
        return None
    name = fn.name() + "_kernel"
    key = hashlib.sha256(
        source.encode() + " ".join((compiler, *KERNEL_FLAGS, ca.CasadiMeta.version(), platform.machine())).encode()
    ).hexdigest()[:20]
    folder = cache_folder()
    library = folder / f"{name}_{key}.so"
    if not library.exists():
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp, f"{name}.c")
            path.write_text(source)
            if not _build(compiler, path, folder, library, KERNEL_FLAGS):
                return None
    try:
        return PointwiseKernel(library, name, fn.n_out())
    except (OSError, AttributeError):  # a damaged cache entry: the caller's map gives the same numbers
        log_once(log, logging.WARNING, "cannot load %s (damaged cache entry?): evaluated by a CasADi map", library)
        return None
