"""The drag towards the surfactant flow (docs/model.md, forces 3 and 4) for in.raft's
``fix python/invoke``: LAMMPS calls ``post_force`` on every rank after each force
evaluation, at t = t0 + step dt, and it adds c(t) (u(x, t) - v) to the rank's own atoms,
u = U(t) x / |x| inside the front R_s(t) and 0 outside it (csrc/flow.c)."""

import numpy as np
from lammps import lammps

_lmp = None
_t0 = _dt = _front = _drag = 0.0


def post_force(ptr, vflag):
    global _lmp, _t0, _dt, _front, _drag
    if _lmp is None:
        _lmp = lammps(ptr=ptr)
        _t0, _dt, _front, _drag = (_lmp.extract_variable(name) for name in ("t0", "dt", "front", "drag"))
    t = _t0 + _lmp.extract_global("ntimestep") * _dt
    front_radius = _front * t ** 0.75
    speed = 0.75 * front_radius / t
    c = _drag / np.sqrt(t)
    # Arrays of the local atoms; the atoms migrate between ranks, so taken afresh each call.
    x = _lmp.numpy.extract_atom("x")[:, :2]
    v = _lmp.numpy.extract_atom("v")[:, :2]
    f = _lmp.numpy.extract_atom("f")[:, :2]
    r = np.hypot(x[:, 0], x[:, 1])
    inside = (r < front_radius) & (r > 0.0)
    u_over_r = np.zeros_like(r)
    u_over_r[inside] = speed / r[inside]
    f += c * (u_over_r[:, None] * x - v)
