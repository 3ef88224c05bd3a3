"""First-call (compile or cache-load) time of the kernels a first ``xphd run`` needs.

Run in a fresh process: ``NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_time.py``
for the cold cache; run it again with the same NUMBA_CACHE_DIR for the warm one.
Prints the time of each step and of the scalar and array paths of solve_impact.
"""
import time

t_start = time.perf_counter()
import numpy as np  # noqa: E402

import xphd  # noqa: E402
try:  # the package of the kernels (after c0c46ce), or the single file before it
    from xphd.solver import _fast as _kernels  # noqa: E402
    from xphd.solver._fast import fastpath, solver, sphere, table  # noqa: E402
    _MODULES = (_kernels, fastpath, solver, sphere, table)
except ImportError:
    from xphd.solver import _kernels  # noqa: E402
    _MODULES = (_kernels,)


def _dispatcher(name):
    """The kernel of that name (its leading underscore dropped in the package)."""
    for module in _MODULES:
        for candidate in (name, name.lstrip("_")):
            if hasattr(module, candidate):
                return getattr(module, candidate)
    raise AttributeError(name)


t_import = time.perf_counter()
print(f"xphd from {xphd.__file__}")
steps = {}


def step(name, fn):
    t0 = time.perf_counter()
    fn()
    steps[name] = time.perf_counter() - t0
    print(f"  {name:28s} {steps[name]:7.2f} s", flush=True)


print(f"  {'import':28s} {t_import - t_start:7.2f} s")
t0, c0 = time.perf_counter(), time.process_time()
step("solve_impact scalar", lambda: xphd.solve_impact(0.1, 0.5, 0.1))
t1 = time.perf_counter()
step("solve_impact array", lambda: xphd.solve_impact(np.full(10, 0.1), 0.5, 0.1))
t2 = time.perf_counter()
step("f_at_t", lambda: _kernels.f_at_t(-3.0, 0.1, 0.5))
step("f_many", lambda: _kernels.f_many(np.full(3, 0.5), np.full(3, 0.1), np.full(3, 0.5),
                                       np.empty(3)))
step("_f_at_h", lambda: _dispatcher("_f_at_h")(0.5, 0.1, 0.5))
for name in ["_tabulate", "solve_one", "solve_many", "count_outside", "_solve_iterative",
             "_solve_prepared", "_solve_chunk", "f_at_t", "f_many", "_f_at_h"]:
    d = _dispatcher(name)
    print(f"    {name:20s} signatures {len(d.signatures)}: {d.signatures}")
print(f"scalar {t1 - t0:.2f} s, array {t2 - t1:.2f} s, total {t2 - t0:.2f} s, "
      f"all {time.perf_counter() - t_start:.2f} s (CPU time of the process from the first "
      f"call {time.process_time() - c0:.2f} s)")
