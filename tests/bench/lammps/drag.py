"""The drag towards the surfactant flow (docs/model.md, forces 3 and 4) for in.raft: on every
rank after each force evaluation, at t = t0 + step dt, it adds c(t) (u(x, t) - v) to the
rank's own atoms, u = U(t) x / |x| inside the front R_s(t) and 0 outside it (csrc/flow.c).

Two ways in: ``post_force`` for ``fix python/invoke`` (a LAMMPS built with its PYTHON
package, as Debian's), which adds to the atoms' forces, and ``external_force`` for ``fix
external pf/callback`` (run_external.py, through LAMMPS's Python module, for a LAMMPS
without PYTHON, as the PyPI wheel), which writes the fix's own force array."""

import numpy as np
from lammps import lammps

_lmp = None
_t0 = _dt = _front = _drag = 0.0


def _setup(lmp) -> None:
    global _lmp, _t0, _dt, _front, _drag
    _lmp = lmp
    _t0, _dt, _front, _drag = (lmp.extract_variable(name) for name in ("t0", "dt", "front", "drag"))


def _force(step, x, v):
    """(fx, fy) of the drag at ``step`` on atoms at x with velocities v, (N, 3) arrays."""
    t = _t0 + step * _dt
    front_radius = _front * t ** 0.75
    speed = 0.75 * front_radius / t
    c = _drag / np.sqrt(t)
    # Column by column: numpy is several times slower on the (N, 2) views, and on hypot and
    # masked division, than on these 1-D ones (measured, 12 000 atoms).
    x0, x1 = x[:, 0], x[:, 1]
    r = np.sqrt(x0 * x0 + x1 * x1)
    # u / r inside the front; at r = 0, x = 0 and the tiny shift keeps u x / r at 0.
    u_over_r = (r < front_radius) * (speed / (r + 1e-300))
    return c * (u_over_r * x0 - v[:, 0]), c * (u_over_r * x1 - v[:, 1])


def post_force(ptr, vflag):
    if _lmp is None:
        _setup(lammps(ptr=ptr))
    # The local atoms' (N, 3) arrays, taken afresh each call (atoms migrate between ranks).
    x, v, f = (_lmp.numpy.extract_atom(name) for name in ("x", "v", "f"))
    fx, fy = _force(_lmp.extract_global("ntimestep"), x, v)
    f[:, 0] += fx
    f[:, 1] += fy


def external_force(lmp, ntimestep, nlocal, tag, x, fext):
    """fix external's callback: fext is the fix's per-atom force, added after the call."""
    if _lmp is None:
        _setup(lmp)
    v = lmp.numpy.extract_atom("v")
    fext[:, 0], fext[:, 1] = _force(ntimestep, x, v[:nlocal])
