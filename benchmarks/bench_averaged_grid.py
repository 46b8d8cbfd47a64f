"""Benchmark: the averaged field on a 1000 x 1000 (W, Theta) grid.

Baseline: CasADi's virtual machine, one mapped call.  Contender: what `evaluate_field` uses, the field's
instructions as one C loop over the points vectorised by the compiler (tippe_bif.compiled.pointwise_kernel,
disk-cached), else the compiled Function in chunks through one mapped Function.  Both run in this process; the script
prints wall times, the ratio, and the largest difference between the two results (they must agree exactly).
"""

import time

import numpy as np

from tippe_bif.model.averaged import OUTPUT_NAMES, averaged_field, evaluate_field


def best_of(fn, repeats=3):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main(n=1000):
    W, T = np.meshgrid(np.linspace(-3, 3, n), np.linspace(0.05, np.pi - 0.05, n))
    params = np.array([0.9, 0.2, 2.25, 0.07])
    for model in ("viscous", "dry", "contensou"):
        field = averaged_field(model)
        vm = field.function.map(W.size)
        t_vm, out_vm = best_of(lambda vm=vm: vm(W.reshape(1, -1), T.reshape(1, -1), params.reshape(-1, 1)), repeats=1)
        evaluate_field(model, W, T, params)  # warm-up: builds the mapped compiled Function
        t_fast, out = best_of(lambda model=model: evaluate_field(model, W, T, params))
        c_vm = np.array(out_vm[OUTPUT_NAMES.index("c_paper")]).reshape(W.shape)
        diff = np.nanmax(np.abs(np.where(np.isfinite(out["c_paper"]), c_vm - out["c_paper"], 0.0)))
        print(
            f"{model:10s} grid {n}x{n}: virtual machine {t_vm:6.2f} s | compiled {t_fast:6.2f} s | "
            f"ratio {t_vm / t_fast:5.1f}x | max |difference| {diff:.1e} | compiled: {field.compiled is not None}"
        )


if __name__ == "__main__":
    main()
