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
    # The local atoms' (N, 3) arrays, taken afresh each call (atoms migrate between ranks).
    # Column by column: numpy is several times slower on the (N, 2) views, and on hypot and
    # masked division, than on these 1-D ones (measured, 12 000 atoms).
    x, v, f = (_lmp.numpy.extract_atom(name) for name in ("x", "v", "f"))
    r = np.sqrt(x[:, 0] * x[:, 0] + x[:, 1] * x[:, 1])
    # u / r inside the front; at r = 0, x = 0 and the tiny shift keeps u x / r at 0.
    u_over_r = (r < front_radius) * (speed / (r + 1e-300))
    f[:, 0] += c * (u_over_r * x[:, 0] - v[:, 0])
    f[:, 1] += c * (u_over_r * x[:, 1] - v[:, 1])
