"""The guess table of the fast path: over x1 = ln(s/(1 - s)), x2 = ln(1 + a/s) and
x3 = ln(1/c) it holds ln tau_mf and ln(t_peak - t_mf), solved by
solver.solve_iterative at its nodes; Lagrange interpolation (3 x 3 x 4 nodes) gives
both to ~1e-4 on most points.
"""
import functools
import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ._jit import helper, kernel
from .layer import lift_scale_of
from .solver import solve_iterative

_GUESS_X1 = (-5.6, 4.0, 39)   # first node, 1/spacing, count: sigma0 0.0037..0.98
_GUESS_X2 = (0.0, 4.0, 35)    # alpha_bar/sigma0 up to ~6000
_GUESS_X3 = (-32.0, 2.0, 109)  # ln(1/c) -32..22
_LOG_D_FLOOR = -60.0  # ln(t_peak - t_mf) where the two coincide in doubles


@helper
def _cell(x, grid):
    """First of the 4 nodes used at x (centred where it can be) and their cubic
    Lagrange weights; -1 outside the grid.  ``grid`` is (first node, 1/spacing,
    count); multiplications only (the weights are guesses: rounding is free)."""
    g = (x - grid[0]) * grid[1]
    if not 0.0 <= g <= grid[2] - 1:
        return -1, (0.0, 0.0, 0.0, 0.0)
    i = min(max(int(g) - 1, 0), grid[2] - 4)
    y = g - i  # in [0, 3]
    y1, y2, y3 = y - 1.0, y - 2.0, y - 3.0
    sixth = 1.0 / 6.0
    return i, (-sixth * y1 * y2 * y3, 0.5 * y * y2 * y3, -0.5 * y * y1 * y3, sixth * y * y1 * y2)


@helper
def _cell3(x, grid):
    """The same for 3 nodes around the nearest one, quadratic weights."""
    g = (x - grid[0]) * grid[1]
    if not 0.0 <= g <= grid[2] - 1:
        return -1, (0.0, 0.0, 0.0)
    i = min(max(int(g + 0.5) - 1, 0), grid[2] - 3)
    y = g - (i + 1)  # in [-1.5, 1.5], 0 at the middle node
    return i, (0.5 * y * (y - 1.0), 1.0 - y * y, 0.5 * y * (y + 1.0))


# strides of the flattened guess table (C order, 2 outputs per node); indices are
# unsigned so Numba adds no wrap-around for negative ones
_STRIDE_X1 = np.uint64(_GUESS_X2[2] * _GUESS_X3[2] * 2)
_STRIDE_X2 = np.uint64(_GUESS_X3[2] * 2)
_STRIDE_X3 = np.uint64(2)


@intrinsic
def _interpolate(typingctx, table, n, wi, wj, wk):
    """Both outputs of the flat table interpolated on the 3x3x4 nodes from index n
    with the weights wi, wj, wk, in LLVM vector code: a node's two outputs and
    the next node's (along x3) are 4 adjacent doubles, one load and one fused
    multiply-add each (Numba's scalar code took 72 loads; this halves the time)."""
    signature = types.UniTuple(types.float64, 2)(table, n, wi, wj, wk)

    def codegen(context, builder, sig, args):
        table, n, wi, wj, wk = args
        data = context.make_array(sig.args[0])(context, builder, table).data
        v4 = ir.VectorType(ir.DoubleType(), 4)
        i32, i64 = ir.IntType(32), ir.IntType(64)
        fma = cgutils.get_or_insert_function(builder.module, ir.FunctionType(v4, [v4] * 3),
                                             "llvm.fma.v4f64")

        def vector(values):
            v = ir.Constant(v4, ir.Undefined)
            for lane, x in enumerate(values):
                v = builder.insert_element(v, x, ir.Constant(i32, lane))
            return v

        def load(offset):  # 4 doubles from table[n + offset]
            p = builder.gep(data, [builder.add(n, ir.Constant(i64, offset))])
            return builder.load(builder.bitcast(p, v4.as_pointer()), align=8)

        def weighted_sum(terms, weights):
            total = None
            for term, w in zip(terms, weights):
                w = vector([w] * 4)
                total = builder.fmul(term, w) if total is None else builder.call(fma, [term, w, total])
            return total

        k = [builder.extract_value(wk, m) for m in range(4)]
        w01, w23 = vector([k[0], k[0], k[1], k[1]]), vector([k[2], k[2], k[3], k[3]])
        st1, st2 = int(_STRIDE_X1), int(_STRIDE_X2)
        planes = []
        for i in range(3):
            lines = []
            for j in range(3):
                base = i * st1 + j * st2
                lines.append(builder.call(fma, [load(base + 4), w23, builder.fmul(load(base), w01)]))
            planes.append(weighted_sum(lines, [builder.extract_value(wj, m) for m in range(3)]))
        total = weighted_sum(planes, [builder.extract_value(wi, m) for m in range(3)])
        lane = [builder.extract_element(total, ir.Constant(i32, m)) for m in range(4)]
        return context.make_tuple(builder, sig.return_type,
                                  [builder.fadd(lane[0], lane[2]), builder.fadd(lane[1], lane[3])])
    return signature, codegen


@helper
def guess(x1, x2, x3, table):
    """Interpolated (ln tau_mf, ln(t_peak - t_mf)); NaN outside the table.  Cubic in
    x3 (the steep coordinate), quadratic in x1 and x2: 36 nodes instead of 64 cost
    ~17 ns less than they lose in accuracy (a second step for a few %)."""
    i, wi = _cell3(x1, _GUESS_X1)
    j, wj = _cell3(x2, _GUESS_X2)
    k, wk = _cell(x3, _GUESS_X3)
    if i < 0 or j < 0 or k < 0:
        return math.nan, math.nan
    n = np.uint64(i) * _STRIDE_X1 + np.uint64(j) * _STRIDE_X2 + np.uint64(k) * _STRIDE_X3
    return _interpolate(table, n, wi, wj, wk)


@kernel
def _tabulate(table):
    """The guess table at its nodes, by solve_iterative."""
    n1, n2, n3 = table.shape[0], table.shape[1], table.shape[2]
    for i in range(n1):
        x1 = _GUESS_X1[0] + i / _GUESS_X1[1]
        s = 1.0 / (1.0 + math.exp(-x1))
        log_one_s = math.log1p(-s)
        lift_scale = lift_scale_of(s)
        for j in range(n2):
            a = math.expm1(_GUESS_X2[0] + j / _GUESS_X2[1]) * s
            for k in range(n3):
                mass_bar = lift_scale * math.exp(_GUESS_X3[0] + k / _GUESS_X3[1])
                _, t_mf, _, t_p, _, _, _, _ = solve_iterative(s, a, mass_bar)
                table[i, j, k, 0] = math.log(log_one_s - t_mf)
                dist = t_p - t_mf
                table[i, j, k, 1] = math.log(dist) if dist > 0.0 else _LOG_D_FLOOR


@functools.cache
def guess_table():
    """The guess table of the fast path, flattened (built on first use, ~0.05 s:
    one thread, so that its compilation needs none of the parallel machinery)."""
    table = np.empty((_GUESS_X1[2], _GUESS_X2[2], _GUESS_X3[2], 2))
    _tabulate(table)
    return table.reshape(-1)
