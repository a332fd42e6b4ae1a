"""Sixteen interleaved partial sums of an array row in four 4-wide vectors, for njit kernels.

The fused kernel adds a stencil run's control-effort terms in interleaved lanes
(:func:`sidt.engine.fused._lane_sum`: lane l takes the terms q with q mod 16 = l), so that
the order of the additions depends on the network alone, never on the threads.  Written as
scalar chains, LLVM keeps them scalar (its SLP vectoriser does not start from loop phis,
and reassociation, which would let the loop vectoriser in, would let it choose the order):
eight chains took ~0.45 cycles per term, ~7 % of an RK4 run on a 10^4-node ring.
:func:`lane_sums16` emits the loop as LLVM IR on four ``<4 x double>`` vectors (lanes 0-3,
4-7, 8-11, 12-15): each lane's additions in order of q, four terms per instruction, and four
independent chains of vector additions (two were bound by the addition's latency).  No
library offers a fixed-order vector reduction for numba.
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

__all__ = ["lane_sums16"]


@intrinsic
def lane_sums16(typingctx, arr, row, m16):  # pragma: no cover - compiled (typed by numba)
    """``(l0, ..., l15)``: lane l is ``0.0 + arr[row, l] + arr[row, l + 16] + ...`` over the
    terms q < ``m16`` with q mod 16 = l, added in order of q (``m16`` a multiple of 16;
    ``arr`` a C-contiguous 2-D float64 array; no bounds checks)."""
    if not (isinstance(arr, types.Array) and arr.ndim == 2 and arr.layout == "C"
            and arr.dtype == types.float64 and isinstance(row, types.Integer)
            and isinstance(m16, types.Integer)):
        return None
    sig = types.UniTuple(types.float64, 16)(arr, row, m16)

    def codegen(context, builder, signature, args):
        aval, rval, mval = args
        ary = context.make_array(signature.args[0])(context, builder, value=aval)
        i64 = ir.IntType(64)
        dbl = ir.DoubleType()
        v4 = ir.VectorType(dbl, 4)
        r = context.cast(builder, rval, signature.args[1], types.int64)
        m = context.cast(builder, mval, signature.args[2], types.int64)
        stride0 = cgutils.unpack_tuple(builder, ary.strides)[0]
        base = builder.gep(builder.bitcast(ary.data, ir.IntType(8).as_pointer()),
                           [builder.mul(r, stride0)])
        dptr = builder.bitcast(base, dbl.as_pointer())
        zero = ir.Constant(v4, [0.0] * 4)
        entry = builder.block
        loop = builder.append_basic_block("lanes16.loop")
        done = builder.append_basic_block("lanes16.done")
        builder.cbranch(builder.icmp_signed(">", m, ir.Constant(i64, 0)), loop, done)
        builder.position_at_end(loop)
        q = builder.phi(i64)
        acc = [builder.phi(v4) for _ in range(4)]
        new = []
        for k in range(4):
            pk = builder.bitcast(builder.gep(dptr, [builder.add(q, ir.Constant(i64, 4 * k))]),
                                 v4.as_pointer())
            new.append(builder.fadd(acc[k], builder.load(pk, align=8)))
        qn = builder.add(q, ir.Constant(i64, 16))
        q.add_incoming(ir.Constant(i64, 0), entry)
        q.add_incoming(qn, loop)
        for a_k, n_k in zip(acc, new):
            a_k.add_incoming(zero, entry)
            a_k.add_incoming(n_k, loop)
        builder.cbranch(builder.icmp_signed("<", qn, m), loop, done)
        builder.position_at_end(done)
        res = [builder.phi(v4) for _ in range(4)]  # (phi nodes first in their block)
        lanes = []
        for r_k, n_k in zip(res, new):
            r_k.add_incoming(zero, entry)
            r_k.add_incoming(n_k, loop)
            lanes += [builder.extract_element(r_k, ir.Constant(ir.IntType(32), j))
                      for j in range(4)]
        return context.make_tuple(builder, signature.return_type, lanes)

    return sig, codegen
