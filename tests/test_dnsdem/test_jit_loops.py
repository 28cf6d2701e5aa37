"""The kernels' loop functions compile without reference counting (``smolagg._jit.LOOP``).

A compiled function increfs and decrefs, atomically, every array it is passed; numba cannot
prune those pairs across branches and loops, and on a shared VM they cost more than a
particle's arithmetic. The functions marked ``LOOP`` carry none. The twin of each check, the
same function compiled the default way, shows the updates the option removes.
"""

from __future__ import annotations

import math
import re
import types

import numba
import numpy as np
import pytest

from dnsdem.dem import contact_laws, particle_step
from dnsdem.dem.fluid_forces import FluidForceModel

pytestmark = [
    pytest.mark.numba,
    pytest.mark.skipif(numba.config.DISABLE_JIT, reason="inspects compiled code"),
]


def _function_ir(dispatcher, name: str) -> str:
    # the LLVM IR of the compiled function whose mangled name contains ``name``
    ir = dispatcher.inspect_llvm(dispatcher.signatures[0])
    bodies = [b for b in re.split(r"^define ", ir, flags=re.M) if name in b[:400]]
    assert bodies, f"{name} not found in the compiled module"
    return "\n".join(bodies)


def _refcounts(ir: str) -> int:
    return ir.count("call void @NRT_incref") + ir.count("call void @NRT_decref")


def _opening_arrays(n: int):
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 2.0 * math.pi, (n, 3))
    buf = particle_step.flight_buffers(n, True)
    return x, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), buf, np.zeros((n, 3))


def test_particle_step_loop_has_no_reference_counting():
    x, v, w, buf, force_avg = _opening_arrays(64)
    pf = FluidForceModel().pack()
    order = np.arange(64)

    @numba.njit(cache=False)
    def opening(order, x, v, w, buf, pf, force_avg):
        particle_step._opening_run(
            0, order.shape[0], order, 3, True, True, True, True, True, True, pf, x, v, w, buf,
            2.0 * math.pi, 1e-4, 20, 1.0, 1.0, force_avg,
        )  # fmt: skip

    opening(order, x, v, w, buf, pf, force_avg)
    assert _refcounts(_function_ir(opening, "_opening_run")) == 0


def test_pair_law_has_no_reference_counting_and_the_default_would():
    # pair_interaction's history and force arrays cross several sub-model calls per pair step
    hist = np.zeros((1, 32))
    contact = np.zeros(1, np.int8)
    v = np.zeros((2, 3))
    w = np.zeros((2, 3))
    force = np.zeros((2, 3))
    torque = np.zeros((2, 3))
    p = np.ones(64)

    @numba.njit(cache=False)
    def pair_step(p, v, w, contact, hist, force, torque):
        return contact_laws.pair_interaction(
            0, False, p, 0, 1, 0.0, 0.0, 3.0, v, w, contact, hist, 0, 1e-6, 0.0, force, torque
        )

    pair_step(p, v, w, contact, hist, force, torque)
    assert _refcounts(_function_ir(pair_step, "pair_interaction")) == 0

    # the same function compiled the default way increfs and decrefs its arrays
    source = contact_laws.pair_interaction
    plain = numba.extending.register_jitable(
        types.FunctionType(source.__code__, source.__globals__, "pair_interaction_plain")
    )

    @numba.njit(cache=False)
    def plain_step(p, v, w, contact, hist, force, torque):
        return plain(
            0, False, p, 0, 1, 0.0, 0.0, 3.0, v, w, contact, hist, 0, 1e-6, 0.0, force, torque
        )

    plain_step(p, v, w, contact, hist, force, torque)
    assert _refcounts(_function_ir(plain_step, "pair_interaction")) > 0


def test_interpolation_prefetches_the_stencil_ahead_and_python_ignores_it():
    from dnsdem import interpolation as ip
    from smolagg._jit import prefetch

    rng = np.random.default_rng(5)
    field = rng.normal(size=(6, 8, 8, 8))
    pos = rng.uniform(0.0, 2.0 * math.pi, (40, 3))
    h = 2.0 * math.pi / 8
    order = ip.cell_order(pos, h, 8)

    @numba.njit(cache=False)
    def chunk(field, pos, order, out, grad):
        ip.interpolate_chunk(field, pos, order, 0, order.shape[0], h, 0, 3, out, grad, True)

    out = np.empty((40, 6))
    grad = np.empty((40, 9))
    chunk(field, pos, order, out, grad)
    ir = chunk.inspect_llvm(chunk.signatures[0])
    assert "@llvm.prefetch" in ir
    # the prefetches change no value: the plain serial interpolation gives the same numbers
    assert np.allclose(out, ip.interpolate(field, pos), rtol=0, atol=1e-12)
    assert prefetch(field, 0, 1, 2, 3) is None  # a no-op outside compiled code
