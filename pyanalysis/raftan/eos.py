"""The raft's equation of state from raftbox's equation-of-state run (``eos.wall_speed > 0``,
docs/mechanics.md#the-equation-of-state-run): the raft squeezed by a wall moving inward at
v_w from R_sys, no surfactant, the fluid at rest, the drag ``eos.drag`` on every disk.

Per frame (lengths in d, forces in k, pressures in k/d):

- the wall R_w(t) = R_sys - v_w (t - t_start) and the packing phi = sum of disk areas /
  (pi R_w^2);
- the wall's pressure P_wall = F_wall / (2 pi R_w), F_wall the file's ``wall_force``;
- the interior's P_in = sum_i tr W_i / (2 pi R_in^2) over the disks with centres inside
  R_in = R_w - ``margin`` (their total virial, contact plus attraction): the stress the
  contacts carry, measured apart from the wall. At rest and uniform the two agree; a wrong
  wall force or a wrong virial breaks that (the tests use it).

From the curve P_wall(phi):

- phi_J, the packing at which the pressure first exceeds ``p_jam`` (default 5 k/d, five times
  the attraction's bond force per diameter): frictionless hard disks cannot be pushed much
  past it, the pressure diverges there (Box2D's contacts are rigid up to their softness, so
  the rise is steep and phi_J hardly depends on ``p_jam``; the measured slope above it is
  the solver's softness, not physics);
- phi(P) at given pressures (the first phi at which P_wall reaches P, from the running maximum
  of P_wall, interpolated in log P): the cohesive raft's compaction curve below jamming;
- the fit P = A (phi - phi_fit)^2 (Arakawa's form) as a straight line of sqrt(P) against phi
  over P in [p_fit_lo, p_fit_hi].

The dynamic floor: the raft dragged inward at about v_w over a radius R_w carries a pressure of
order c v_w R_w phi / (pi/4 <d^2>) without any jamming; ``floor`` reports that estimate, and a
pressure below a few times it is rate, not structure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import TrajectoryError

__all__ = ["EosCurve", "eos_curve", "phi_at_pressure", "jamming_packing", "fit_quadratic",
           "summary", "PRESSURES"]

# The pressures (k/d) at which phi(P) is reported.
PRESSURES = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)


@dataclass
class EosCurve:
    """One equation-of-state run: per frame from frame 1 on (frame 0 has solved no contact)
    ``time`` (tau), ``wall_radius`` (d), ``phi``, ``P_wall`` and ``P_in`` (k/d)."""

    path: str
    time: np.ndarray
    wall_radius: np.ndarray
    phi: np.ndarray
    P_wall: np.ndarray
    P_in: np.ndarray
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def floor(self) -> float:
        """The dynamic pressure of dragging the raft inward at v_w, c v_w R_sys phi_init /
        (pi <d^2> / 4), k/d: the pressure a rate-independent curve must stand clear of."""
        p = self.params
        return p["drag"] * p["wall_speed"] * p["R_sys"] * p["phi_init"] / (np.pi / 4 * p["d2"])


def eos_curve(traj, margin: float = 3.0) -> EosCurve:
    """The :class:`EosCurve` of ``traj``, a trajectory of an equation-of-state run with stress;
    ``margin`` (d) is how far inside the wall the interior ends. Raises
    :class:`TrajectoryError` for another kind of file."""
    v = traj.param("eos", "wall_speed")
    if not v or v <= 0:
        raise TrajectoryError(f"{traj.path}: not an equation-of-state run (eos.wall_speed is "
                              f"{v!r}; run raftbox with eos.wall_speed > 0)")
    if not traj.has_stress or "wall_force" not in traj.observables:
        raise TrajectoryError(f"{traj.path}: no stress in this file (run raftbox with "
                              f"run.stress = true)")
    R = float(traj.system_radius)
    t0 = float(traj.parameters.get("t_start", traj.time[0]))
    area = float(np.sum(np.pi * traj.diameter ** 2 / 4))
    frames = range(1, traj.n_frames)
    time = traj.time[1:]
    Rw = R - v * (time - t0)
    phi = area / (np.pi * Rw ** 2)
    P_wall = traj.observables["wall_force"][1:] / (2 * np.pi * Rw)
    P_in = np.empty(len(time))
    for k, i in enumerate(frames):
        x = traj.positions(i)
        W = traj.virial(i, "contact") + traj.virial(i, "attraction")
        R_in = Rw[k] - margin
        inside = np.hypot(x[:, 0], x[:, 1]) < R_in
        P_in[k] = np.sum(W[inside, 0] + W[inside, 1]) / (2 * np.pi * R_in ** 2)
    params = {"R_sys": R, "wall_speed": float(v), "drag": float(traj.param("eos", "drag")),
              "attraction": float(traj.param("forces", "attraction")),
              "relax_time": float(traj.param("system", "relax_time", 0.0) or 0.0),
              "phi_init": float(traj.phi_init), "seed": traj.parameters.get("seed"),
              "engine": traj.parameters.get("engine"),
              "raftbox_build": traj.parameters.get("raftbox_build"),
              "particles": int(traj.n_particles), "d2": float(np.mean(traj.diameter ** 2))}
    return EosCurve(path=traj.path, time=time, wall_radius=Rw, phi=phi, P_wall=P_wall,
                    P_in=P_in, params=params)


def phi_at_pressure(phi: np.ndarray, P: np.ndarray, pressure: float) -> float:
    """The first packing at which the running maximum of P reaches ``pressure`` (k/d),
    interpolated linearly in log P between the frames about it; NaN if it never does."""
    run = np.maximum.accumulate(np.where(np.isfinite(P), P, -np.inf))
    above = np.flatnonzero(run >= pressure)
    if above.size == 0:
        return float("nan")
    k = int(above[0])
    if k == 0 or run[k - 1] <= 0:
        return float(phi[k])
    lo, hi = np.log(run[k - 1]), np.log(run[k])
    w = (np.log(pressure) - lo) / (hi - lo) if hi > lo else 1.0
    return float(phi[k - 1] + w * (phi[k] - phi[k - 1]))


def jamming_packing(curve: EosCurve, p_jam: float = 5.0) -> float:
    """phi_J: where P_wall first exceeds ``p_jam`` (k/d)."""
    return phi_at_pressure(curve.phi, curve.P_wall, p_jam)


def fit_quadratic(curve: EosCurve, p_lo: float, p_hi: float) -> dict[str, float | int | None]:
    """P = A (phi - phi_fit)^2 fitted as sqrt(P) = sqrt(A) (phi - phi_fit) by least squares over
    the frames with p_lo <= P_wall <= p_hi (k/d) up to where P_wall first exceeds p_hi; A in
    k/d. None values without three such frames."""
    first_over = np.flatnonzero(curve.P_wall > p_hi)
    end = int(first_over[0]) if first_over.size else curve.P_wall.size
    P, phi = curve.P_wall[:end], curve.phi[:end]
    sel = (P >= p_lo) & (P <= p_hi)
    if np.count_nonzero(sel) < 3:
        return {"A": None, "phi_fit": None, "points": int(np.count_nonzero(sel))}
    slope, intercept = np.polyfit(phi[sel], np.sqrt(P[sel]), 1)
    if slope <= 0:
        return {"A": None, "phi_fit": None, "points": int(np.count_nonzero(sel))}
    return {"A": float(slope ** 2), "phi_fit": float(-intercept / slope),
            "points": int(np.count_nonzero(sel))}


def summary(curve: EosCurve, p_jam: float = 5.0, p_fit: tuple[float, float] = (0.05, 2.0)
            ) -> dict[str, Any]:
    """The JSON of ``raftan eos`` for one run (docs/mechanics.md#raftan-eos)."""
    hi = curve.P_wall > 0.5 * p_jam
    agree = None
    if np.any(hi):    # the wall against the interior where the raft is jammed
        agree = float(np.median(curve.P_in[hi] / curve.P_wall[hi]))
    return {
        "file": curve.path,
        "parameters": curve.params,
        "floor": curve.floor,
        "p_jam": p_jam,
        "phi_J": jamming_packing(curve, p_jam),
        "phi_at": {f"{p:g}": phi_at_pressure(curve.phi, curve.P_wall, p) for p in PRESSURES},
        "fit": {"p_lo": p_fit[0], "p_hi": p_fit[1], **fit_quadratic(curve, *p_fit)},
        "interior_over_wall_jammed": agree,
        "series": {"time": curve.time.tolist(), "wall_radius": curve.wall_radius.tolist(),
                   "phi": curve.phi.tolist(), "P_wall": curve.P_wall.tolist(),
                   "P_in": curve.P_in.tolist()},
    }
