"""Bit tricks and floating-point helpers: vectorisable exp and log (plain arithmetic on
the bits: libm's are calls, which keep LLVM from vectorising a loop), ln(1 + y) and
x exp(dz) by short series, and a count of entries outside a range.
"""
import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ._jit import helper, helper_py, kernel

_LN2_HI = 6.93147180369123816490e-01  # ln 2 in 32 bits (k ln2_hi exact), fdlibm's
_LN2_LO = 1.90821492927058770002e-10
_EXP_TAYLOR = tuple(1.0 / math.factorial(n) for n in range(13))


@helper_py
def log1p_nonnegative(y):
    """ln(1 + y), y >= 0: by its series below 1e-3 (truncation < y^6/7 relative: the
    deep points' case), else libm's."""
    if y < 1e-3:
        return y * (1.0 - y * (0.5 - y * (1.0 / 3.0 - y * (0.25 - y * (0.2 - y / 6.0)))))
    return math.log1p(y)


@helper
def times_exp(x, dz):
    """x exp(dz), by the series for the small last steps of an iteration."""
    if abs(dz) < 1e-4:  # series error < dz^4/24 < 5e-18
        return x * (1.0 + dz * (1.0 + dz * (0.5 + dz / 6.0)))
    return x * math.exp(dz)


@intrinsic
def _bits_as_float(typingctx, x):
    """The float64 with the bits of the int64 x."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@intrinsic
def _float_as_bits(typingctx, x):
    """The int64 with the bits of the float64 x."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@helper_py
def exp_arith(x):
    """exp(x) for -708 <= x <= 709 within 2.5 ulp of the exact value (2.1 measured;
    Cody-Waite reduction to |r| <= ln2/2, Taylor to r^12: truncation < 2e-17)."""
    x = min(max(x, -708.0), 709.0)
    n = math.floor(x * (1.0 / math.log(2.0)) + 0.5)
    r = (x - n * _LN2_HI) - n * _LN2_LO
    c = _EXP_TAYLOR
    p = c[12]
    for i in range(11, -1, -1):
        p = p * r + c[i]
    return p * _bits_as_float((np.int64(n) + 1023) << 52)


_LOG_SERIES = tuple(1.0 / (2 * n + 1) for n in range(11))


@helper_py
def log_arith(x):
    """ln x for positive finite x within 2.5 ulp of the exact value (2.2 measured):
    x = m 2^n with m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh((m - 1)/(m + 1)) by
    its series."""
    subnormal = x < 2.2250738585072014e-308  # scaled up by 2^54 first
    bits = _float_as_bits(x * 18014398509481984.0 if subnormal else x)
    n = ((bits >> 52) & 0x7FF) - (1023 + 54 if subnormal else 1023)
    m = _bits_as_float((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # [1, 2)
    big = m > 1.4142135623730951
    m = 0.5 * m if big else m
    n = n + 1 if big else n
    z = (m - 1.0) / (m + 1.0)
    z2 = z * z
    c = _LOG_SERIES
    p = c[10]
    for i in range(9, -1, -1):
        p = p * z2 + c[i]
    return n * _LN2_HI + (2.0 * z * p + n * _LN2_LO)


@helper_py
def log1p_arith(x):
    """ln(1 + x) for x > -1 within 2.5 ulp (2.1 measured for x = -sigma0): ln of the
    rounded 1 + x, corrected by the rounding error over 1 + x (Goldberg's)."""
    y = 1.0 + x
    return log_arith(y) - ((y - 1.0) - x) / y


@kernel
def count_outside(x, low, high, low_open, high_open):
    """How many entries of x lie outside the range (NaN and +-inf always do)."""
    count = 0
    for i in range(x.size):
        v = x[i]
        inside = ((v > low) if low_open else (v >= low)) and ((v < high) if high_open else (v <= high))
        count += not (inside and abs(v) < math.inf)
    return count
