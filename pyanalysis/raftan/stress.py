"""The band's stress from raftbox's per-disk virials (``run.stress``, docs/output-format.md#stress).

Conventions (lengths in d, forces in k, so a 2-D stress is in k/d, the unit of dgamma):

- raftbox writes each disk's virial W_i = (1/2) sum_j r_ij (x) f_ij (k d) of its contact forces
  (the wall's included) and of its attraction, r_ij = x_i - x_j and f_ij the force of j on i.
  A pressed contact has tr W > 0, the attraction tr W < 0.
- The stress of a region of area A holding the centres of a set of disks is
  sigma = -(1/A) sum_i W_i (tension positive), its pressure P = -(sigma_rr + sigma_tt)/2 =
  sum_i tr W_i / (2 A) (compression positive). The azimuthal averages sigma_rr(r),
  sigma_tt(r) and P(r) take for A the annulus [r_k, r_k + dr) (:func:`radial_stress`): like
  phi_theta, but each disk's virial counted where its centre is (a smearing of about d).
  A disk's own pressure p_i = tr W_i / (2 A_i) takes its Voronoi cell A_i
  (:func:`raftan.voronoi.voronoi_packing`, the wall closing the cells next to it).
- The drag on disk i is F_i = -c (v_i - u(x_i)) (model.md), u = U e_r inside the front R_s,
  U = (3/4) R_s / t, and 0 outside; c(t) is the file's drag coefficient, 0 outside R_s with
  ``surfactant.drag_region = front``.

Radial force balance. For an axisymmetric raft at rest, d sigma_rr/dr + (sigma_rr -
sigma_tt)/r + f_r = 0, f_r the radial drag per area. Integrated across the band from a
radius a inside the hole (where the stress vanishes) to b ahead of it,

    sigma_rr(b) - sigma_rr(a) = -(D + H),  D = int_a^b f_r dr,  H = int_a^b (sigma_rr - sigma_tt)/r dr,

D the drag per unit length of the band's circumference (k/d) and H the hoop term (the band's
curvature). Both integrals are sums over the disks between a and b, each weighted by 1/(2 pi r_i)
(D = sum F_r,i / (2 pi r_i), H = -sum (W_rr - W_tt)_i / (2 pi r_i^2)): no binning.
:func:`band_balance` measures the three terms; inertia (m dv/dt) and the smearing of the
virials over a disk are what the balance leaves out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .voronoi import voronoi_packing

__all__ = ["polar_components", "disk_pressure", "drag_forces", "radial_stress", "RadialStress",
           "band_balance", "BandBalance", "hoop_near", "virial_sum", "BandStress", "band_stress",
           "crack_birth_hoop", "stress_summary", "SERIES_KEYS", "STRESS_DR", "profile_bins",
           "frame_pressure"]


def polar_components(positions: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]:
    """(W_rr, W_tt, r) of virials ``W`` (N, 3: xx, yy, xy, k d) at ``positions`` (N, 2, d):
    e_r . W . e_r and e_t . W . e_t (k d) and each centre's radius r (d). A centre at the
    origin takes e_r = e_x."""
    x, y = positions[:, 0], positions[:, 1]
    r = np.hypot(x, y)
    safe = np.where(r > 0, r, 1.0)
    c, s = np.where(r > 0, x / safe, 1.0), np.where(r > 0, y / safe, 0.0)
    xx, yy, xy = W[:, 0], W[:, 1], W[:, 2]
    rr = c * c * xx + s * s * yy + 2.0 * c * s * xy
    tt = s * s * xx + c * c * yy - 2.0 * c * s * xy
    return rr, tt, r


def disk_pressure(positions: np.ndarray, diameters: np.ndarray, W: np.ndarray,
                  wall_radius: float | None) -> np.ndarray:
    """Each disk's pressure p_i = tr W_i / (2 A_i), A_i its Voronoi cell (d^2), in k/d,
    float64 (N,); NaN where the cell is unbounded. Compression positive."""
    local_phi = voronoi_packing(positions, diameters, wall_radius)
    cell = np.pi * (0.5 * np.asarray(diameters, float)) ** 2 / local_phi
    return (W[:, 0] + W[:, 1]) / (2.0 * cell)


def drag_forces(positions: np.ndarray, velocities: np.ndarray, time: float,
                front_radius: float, drag_coefficient: float,
                drag_region: str = "everywhere", flowing: bool = True) -> np.ndarray:
    """The drag F_i = -c (v_i - u(x_i)) on every disk (k), float64 (N, 2): u = U e_r inside the
    front R_s (d), U = (3/4) R_s / t (d/tau, t in tau), 0 outside; c (k tau/d) acts on every
    disk, or with ``drag_region = "front"`` only inside R_s. ``flowing`` False: the water at
    rest everywhere (the relaxation, the equation-of-state protocol)."""
    x, y = positions[:, 0], positions[:, 1]
    r = np.hypot(x, y)
    inside = r < front_radius
    u = np.zeros_like(positions)
    if flowing and time > 0:
        U = 0.75 * front_radius / time
        safe = np.where(r > 0, r, 1.0)
        u[:, 0] = np.where(inside, U * x / safe, 0.0)
        u[:, 1] = np.where(inside, U * y / safe, 0.0)
    c = np.full(r.shape, float(drag_coefficient))
    if drag_region == "front":
        c = np.where(inside, c, 0.0)
    return -c[:, None] * (velocities - u)


@dataclass
class RadialStress:
    """Azimuthal averages on the annuli [edges[k], edges[k + 1]): sigma_rr, sigma_tt
    (tension positive) and P (compression positive), k/d, float64 (K,) each."""

    edges: np.ndarray
    sigma_rr: np.ndarray
    sigma_tt: np.ndarray
    pressure: np.ndarray

    @property
    def r(self) -> np.ndarray:
        return 0.5 * (self.edges[1:] + self.edges[:-1])


def radial_stress(positions: np.ndarray, W: np.ndarray, dr: float, n_bins: int
                  ) -> RadialStress:
    """sigma_rr(r), sigma_tt(r), P(r) from the virials ``W`` (N, 3, k d) of the disks at
    ``positions`` (N, 2, d) in ``n_bins`` annuli of width ``dr`` (d) from the origin; each
    virial counted in the annulus of its disk's centre, divided by the annulus' area."""
    rr, tt, r = polar_components(positions, W)
    edges = np.arange(n_bins + 1, dtype=float) * dr
    k = np.floor(r / dr).astype(np.int64)
    keep = k < n_bins
    area = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
    srr = -np.bincount(k[keep], weights=rr[keep], minlength=n_bins) / area
    stt = -np.bincount(k[keep], weights=tt[keep], minlength=n_bins) / area
    return RadialStress(edges=edges, sigma_rr=srr, sigma_tt=stt, pressure=-0.5 * (srr + stt))


@dataclass
class BandBalance:
    """The radial force balance across [a, b] (d): ``jump`` = sigma_rr(b) - sigma_rr(a) from
    annuli of width ``width`` centred on a and b; ``drag`` D and ``hoop`` H (k/d, module
    docstring); ``residual`` = jump + D + H, which vanishes at rest. ``push`` is D from a to
    ``r_peak``, the radius of the largest P(r) in [a, b] (``P_peak``, k/d)."""

    a: float
    b: float
    width: float
    jump: float
    drag: float
    hoop: float
    residual: float
    r_peak: float
    P_peak: float
    push: float

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.__dict__.items()}


def _annulus_sigma_rr(rr: np.ndarray, r: np.ndarray, centre: float, width: float) -> float:
    lo, hi = max(centre - 0.5 * width, 0.0), centre + 0.5 * width
    sel = (r >= lo) & (r < hi)
    return float(-rr[sel].sum() / (np.pi * (hi * hi - lo * lo)))


def band_balance(positions: np.ndarray, W: np.ndarray, drag: np.ndarray, a: float, b: float,
                 width: float = 2.0, dr: float = 1.0) -> BandBalance:
    """The terms of the radial force balance (module docstring) across [a, b] (d), from the
    total virials ``W`` (N, 3, k d; contact plus attraction) and the drag forces ``drag``
    (N, 2, k) of the disks at ``positions`` (N, 2, d). sigma_rr(a) and sigma_rr(b) are read on
    annuli ``width`` wide; P(r) for the peak on annuli ``dr`` wide."""
    rr, tt, r = polar_components(positions, W)
    sel = (r >= a) & (r < b) & (r > 0)
    rs = r[sel]
    F_r = (drag[sel, 0] * positions[sel, 0] + drag[sel, 1] * positions[sel, 1]) / rs
    D = float(np.sum(F_r / (2.0 * np.pi * rs)))
    H = float(-np.sum((rr[sel] - tt[sel]) / (2.0 * np.pi * rs * rs)))
    jump = _annulus_sigma_rr(rr, r, b, width) - _annulus_sigma_rr(rr, r, a, width)
    n = int(np.ceil(b / dr))
    prof = radial_stress(positions, W, dr, n)
    inband = (prof.r >= a) & (prof.r < b)
    if np.any(inband):
        k = int(np.flatnonzero(inband)[np.argmax(prof.pressure[inband])])
        r_peak, P_peak = float(prof.r[k]), float(prof.pressure[k])
    else:
        r_peak, P_peak = float("nan"), float("nan")
    push_sel = sel & (r < r_peak) if np.isfinite(r_peak) else np.zeros_like(sel)
    rp = r[push_sel]
    F_rp = (drag[push_sel, 0] * positions[push_sel, 0]
            + drag[push_sel, 1] * positions[push_sel, 1]) / rp
    push = float(np.sum(F_rp / (2.0 * np.pi * rp)))
    return BandBalance(a=a, b=b, width=width, jump=jump, drag=D, hoop=H,
                       residual=jump + D + H, r_peak=r_peak, P_peak=P_peak, push=push)


def hoop_near(positions: np.ndarray, W: np.ndarray, r_lo: float, r_hi: float,
              theta: float | None = None, half_width: float | None = None) -> float:
    """The hoop stress sigma_tt (k/d, tension positive) of the disks with centres in
    [r_lo, r_hi) (d): -sum W_tt / area, the area that of the annulus or, with ``theta`` and
    ``half_width`` (radians), of its sector theta +- half_width. NaN without disks."""
    _, tt, r = polar_components(positions, W)
    sel = (r >= r_lo) & (r < r_hi)
    area = np.pi * (r_hi * r_hi - r_lo * r_lo)
    if theta is not None and half_width is not None:
        ang = np.arctan2(positions[:, 1], positions[:, 0])
        dth = np.angle(np.exp(1j * (ang - theta)))
        sel &= np.abs(dth) <= half_width
        area *= half_width / np.pi
    if not np.any(sel):
        return float("nan")
    return float(-tt[sel].sum() / area)


def virial_sum(positions: np.ndarray, W: np.ndarray, forces: np.ndarray) -> tuple[float, float]:
    """(sum_i tr W_i, -sum_i x_i . F_i) in k d: equal for a raft at rest under the external
    forces ``forces`` (N, 2, k) when ``W`` (N, 3) holds every pair force and the wall's (the
    virial theorem, stress.h)."""
    return (float(np.sum(W[:, 0] + W[:, 1])),
            float(-np.sum(positions[:, 0] * forces[:, 0] + positions[:, 1] * forces[:, 1])))


# ------------------------------------------------------------------ the band over a run
# The width of the annuli of the band's stress profiles (d; raftan analyze's, the JSON's dr).
STRESS_DR = 1.0
# The ring at the trailing edge whose hoop stress is reported: [R_T, R_T + TRAILING_RING) (d).
TRAILING_RING = 2.0
# The band's balance is taken across [R_T - BALANCE_MARGIN, R_L + BALANCE_MARGIN] (d): the
# inner end in the hole, the outer ahead of the band, each read on an annulus 2 d wide.
BALANCE_MARGIN = 2.0


@dataclass
class BandStress:
    """The band's stress over a run (k/d; docs/mechanics.md): azimuthal profiles
    ``sigma_rr``, ``sigma_tt``, ``pressure`` (F, K) on annuli ``dr`` wide (``r`` their
    centres, d), the total virial's (contact plus attraction); and per frame (F,) the balance
    terms of :func:`band_balance` across [R_T - 2 d, R_L + 2 d] and the hoop stress
    ``sigma_tt_trailing`` of the ring [R_T, R_T + 2 d). NaN where a frame has no band.
    ``contact_pressure`` is the pressure of the contact virial alone at ``r_peak`` (the
    cohesive prestress the attraction balances, plus the load)."""

    r: np.ndarray
    dr: float
    sigma_rr: np.ndarray
    sigma_tt: np.ndarray
    pressure: np.ndarray
    series: dict[str, np.ndarray]


SERIES_KEYS = ("P_peak", "r_peak", "contact_pressure", "drag", "push", "hoop", "jump",
               "residual", "sigma_tt_trailing")


def profile_bins(traj, R_L: np.ndarray, dr: float = STRESS_DR) -> int:
    """How many annuli ``dr`` wide (d) :func:`band_stress`'s profiles have: out to the wall,
    or without one to 10 d beyond the largest leading edge ``R_L`` (F,) d."""
    R_sys = traj.system_radius or float(np.nanmax(R_L) + 10)
    return int(np.ceil(R_sys / dr))


def frame_pressure(traj, frame: int, dr: float, n_bins: int) -> np.ndarray:
    """P(r) (k/d) of one frame on :func:`band_stress`'s annuli, (``n_bins``,): the same
    values as its ``pressure[frame]``."""
    W = traj.virial(frame, "contact") + traj.virial(frame, "attraction")
    return radial_stress(traj.positions(frame), W, dr, n_bins).pressure


def band_stress(traj, R_T: np.ndarray, R_L: np.ndarray, dr: float = STRESS_DR) -> BandStress:
    """:class:`BandStress` of every complete frame of ``traj`` (a trajectory with
    ``has_stress``), the band between ``R_T`` and ``R_L`` (F,) in d."""
    F = traj.n_frames
    K = profile_bins(traj, R_L, dr)
    prof = {k: np.full((F, K), np.nan) for k in ("sigma_rr", "sigma_tt", "pressure")}
    series = {k: np.full(F, np.nan) for k in SERIES_KEYS}
    front = traj.observables.get("front_radius")
    drag_c = traj.observables.get("drag_coefficient")
    region = str(traj.param("surfactant", "drag_region", "everywhere"))
    for i in range(F):
        x = traj.positions(i)
        Wc = traj.virial(i, "contact")
        W = Wc + traj.virial(i, "attraction")
        p = radial_stress(x, W, dr, K)
        prof["sigma_rr"][i], prof["sigma_tt"][i], prof["pressure"][i] = \
            p.sigma_rr, p.sigma_tt, p.pressure
        if not (np.isfinite(R_T[i]) and np.isfinite(R_L[i])) or front is None:
            continue
        v = traj.velocities(i)
        Fd = drag_forces(x, v, float(traj.time[i]), float(front[i]), float(drag_c[i]), region)
        b = band_balance(x, W, Fd, max(R_T[i] - BALANCE_MARGIN, 0.5), R_L[i] + BALANCE_MARGIN,
                         dr=dr)
        for k in ("P_peak", "r_peak", "drag", "push", "hoop", "jump", "residual"):
            series[k][i] = getattr(b, k)
        if np.isfinite(b.r_peak):
            pc = radial_stress(x, Wc, dr, K).pressure
            series["contact_pressure"][i] = pc[int(b.r_peak // dr)]
        series["sigma_tt_trailing"][i] = hoop_near(x, W, R_T[i], R_T[i] + TRAILING_RING)
    return BandStress(r=(np.arange(K) + 0.5) * dr, dr=dr, series=series, **prof)


def crack_birth_hoop(traj, R_T: np.ndarray, W: np.ndarray, births: list[tuple[int, float]]
                     ) -> list[dict[str, float]]:
    """For each crack born at frame f at angle theta (degrees), the hoop stress (k/d) of the
    trailing-edge ring [R_T, R_T + 2 d) in the sector theta +- max(W, 2 d) / R_T at the frame
    before its birth (where it opens: the crack is not there yet) and at its birth, and the
    whole ring's at the frame before."""
    out = []
    for f, theta in births:
        entry: dict[str, float] = {"born_frame": int(f), "theta_deg": float(theta)}
        for key, g in (("before", f - 1), ("at_birth", f)):
            if g < 0 or not np.isfinite(R_T[g]):
                entry[f"sigma_tt_sector_{key}"] = float("nan")
                continue
            x = traj.positions(g)
            Wt = traj.virial(g, "contact") + traj.virial(g, "attraction")
            half = max(float(W[g]) if np.isfinite(W[g]) else 2.0, 2.0) / max(R_T[g], 1.0)
            entry[f"sigma_tt_sector_{key}"] = hoop_near(x, Wt, R_T[g], R_T[g] + TRAILING_RING,
                                                        np.radians(theta), half)
            if key == "before":
                entry["sigma_tt_ring_before"] = hoop_near(x, Wt, R_T[g], R_T[g] + TRAILING_RING)
        out.append(entry)
    return out


def stress_summary(bs: BandStress, time: np.ndarray, frame_star: int | None,
                   dgamma: float | None, births: list[dict[str, float]]) -> dict:
    """The JSON section ``stress`` of ``raftan analyze`` (docs/analysis.md#stress): the
    series, their values at t* (``frame_star``) and their means from t* on (``late``), the
    late push and peak pressure over dgamma, and the hoop stress at each crack's birth."""
    ser = {k: v.tolist() for k, v in bs.series.items()}
    at_star = late = None
    if frame_star is not None:
        at_star = {k: float(v[frame_star]) for k, v in bs.series.items()}
        late = {k: float(np.nanmean(v[frame_star:])) if np.any(np.isfinite(v[frame_star:]))
                else float("nan") for k, v in bs.series.items()}
    ratios = None
    if late is not None and dgamma:
        ratios = {"push_over_dgamma": late["push"] / dgamma,
                  "P_peak_over_dgamma": late["P_peak"] / dgamma,
                  "contact_pressure_over_dgamma": late["contact_pressure"] / dgamma}
    return {"dr": bs.dr, "balance_margin": BALANCE_MARGIN, "trailing_ring": TRAILING_RING,
            "series": ser, "at_t_star": at_star, "late": late, "dgamma": dgamma,
            "ratios": ratios, "crack_births": births}
