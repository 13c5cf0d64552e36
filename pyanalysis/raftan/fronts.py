"""Band edges R_T, R_L, W, the jamming point (phi*, t*) and power-law fits.

Definitions (all lengths in d, times in tau), applied to each frame's phi_theta(r)
after a boxcar smoothing of width ``smooth`` (default 1.5 d) along r:

- peak phi_p(t), at radius r_p(t): the maximum of the smoothed profile for
  ``r_min <= r <= R_sys - wall_margin``, where r_min is the larger of ``min_radius``
  (default 3 d) and half the surfactant front radius R_s(t) (the band lies outside the
  front; small inner annuli hold too few disks for a meaningful maximum).
- trailing edge R_T(t): going inward from r_p, the first radius where the smoothed
  profile falls to phi_p / 2: the half-height point between the particle-free hole (0)
  and the band peak. Linear interpolation between bin centres.
- leading edge R_L(t): going outward from r_p, the first radius where the smoothed profile
  falls to (phi_p + phi_0) / 2: the half-height point between the peak and the
  undisturbed level phi_0 (the initial packing fraction phi_init). Undefined (NaN) when
  the peak stands less than ``min_contrast`` (default 0.05) above phi_0: there is no band.
- W(t) = R_L(t) - R_T(t).
- phi* and t*: a hinge fitted by least squares to the peak against ln t,
  phi_p = phi* + s * min(0, ln t - ln t*): the peak rises (linearly in ln t) until t* and is
  flat at phi* afterwards. t* is the onset of saturation, phi* the saturated peak (the mean
  peak from t* on). The hinge is fitted twice: to all frames, then only to the frames after
  the peak last stood below (phi_0 + phi*) / 2, so that the early rise's shape does not
  bias t*.
  The run has jammed when (i) at least ``min_frames_after`` (default 3) frames lie at or
  after t*, (ii) the peak rises over [t*, t_end] (a straight-line fit against ln t over
  those frames) by less than ``tol`` (default 0.02) or by less than twice that rise's
  standard error (a noisy plateau), and (iii) phi* stands at least
  ``min_contrast`` above phi_0. When the fitted rise before t* is below ``tol`` the peak is
  taken as flat from the first frame on: t* is then the first frame's time and only an
  upper bound (``t_star_upper_bound``). The knee is kept as ``t_knee`` even when (i) to
  (iii) fail: the end of the band's formation, where its slow creep begins.
- Saturation time t_sat (a second, steadier estimate of t*; :func:`saturation_time`): the
  first time the monotone (isotonic, non-decreasing in t) least-squares fit of the peak
  series reaches phi_0 + ``level`` (phi_late - phi_0), default level 0.95, where phi_late is
  the mean peak over the last ``late`` (default 1/4) of the run in ln t; linear in ln t
  between frames. The hinge's knee rests on where one noisy frame or two sit against a
  plateau that creeps; t_sat uses every frame through the monotone fit and one plateau
  mean over many frames. For a rise linear in ln t from t_0 to a flat plateau at t_j it is
  t_0 (t_j / t_0)^level; for phi_0 + D (1 - exp(-t / tau)) it is tau ln(1 / (1 - level)).
- R* = R_T(t*) and W* = W(t*), interpolated linearly in t between frames.
- Scaling exponents: least-squares fit of ln X = ln A + beta ln t over the frames with
  t >= fit_from * t* (default 0.4 t*), for X = R_L, R_T, W and the surfactant front R_s;
  beta's uncertainty is the standard error of the slope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy.optimize import isotonic_regression
from scipy.ndimage import uniform_filter1d

__all__ = ["BandEdges", "band_edges", "Jamming", "find_jamming", "Saturation",
           "saturation_time", "PowerLaw", "fit_power_law", "interp_at"]


@dataclass
class BandEdges:
    """Band edges of F frames; all arrays float64 (F,), NaN where undefined."""

    R_T: np.ndarray      # trailing edge, d
    R_L: np.ndarray      # leading edge, d
    W: np.ndarray        # band width R_L - R_T, d
    peak: np.ndarray     # peak of the smoothed profile phi_p
    r_peak: np.ndarray   # radius of the peak, d


def smooth_profiles(phi: np.ndarray, dr: float, smooth: float) -> np.ndarray:
    """Boxcar-smooth profiles along r. phi: (F, K) or (K,); smooth: window width in d."""
    n = max(1, int(round(smooth / dr)))
    if n == 1:
        return np.asarray(phi, dtype=float)
    return uniform_filter1d(np.asarray(phi, dtype=float), size=n, axis=-1, mode="nearest")


def band_edges(r: np.ndarray, phi: np.ndarray, phi_0: float, *,
               smooth: float = 1.5, front_radius: np.ndarray | None = None,
               r_wall: float | None = None, min_radius: float = 3.0,
               wall_margin: float = 5.0, min_contrast: float = 0.05) -> BandEdges:
    """R_T, R_L, W and the peak for every frame (definitions in the module docstring).

    Parameters
    ----------
    r : (K,) bin centres, d, uniformly spaced
    phi : (F, K) phi_theta profiles
    phi_0 : undisturbed packing fraction
    smooth : smoothing window, d
    front_radius : (F,) surfactant front R_s, d, or None
    r_wall : R_sys, d, or None (no wall margin applied)
    """
    phi = np.atleast_2d(np.asarray(phi, dtype=float))
    F, K = phi.shape
    dr = float(r[1] - r[0]) if K > 1 else 1.0
    ps = smooth_profiles(phi, dr, smooth)
    r_lo = np.full(F, float(min_radius))
    if front_radius is not None:
        r_lo = np.maximum(r_lo, 0.5 * np.asarray(front_radius, dtype=float))
    r_hi = (r_wall - wall_margin) if r_wall else np.inf
    window = (r[None, :] >= r_lo[:, None]) & (r[None, :] <= r_hi)
    window[~window.any(axis=1)] = True                      # degenerate: search everywhere
    masked = np.where(window, ps, -np.inf)
    kp = np.argmax(masked, axis=1)
    rows = np.arange(F)
    peak = ps[rows, kp]
    idx = np.arange(K)[None, :]

    # Trailing edge: last bin inward of the peak that is below phi_p / 2.
    lev_t = 0.5 * peak
    below = (ps < lev_t[:, None]) & (idx < kp[:, None])
    has_t = below.any(axis=1)
    k0 = K - 1 - np.argmax(below[:, ::-1], axis=1)          # last True
    R_T = _crossing(r, ps, rows, k0, k0 + 1, lev_t, has_t)

    # Leading edge: first bin outward of the peak below (phi_p + phi_0) / 2.
    lev_l = 0.5 * (peak + phi_0)
    below = (ps < lev_l[:, None]) & (idx > kp[:, None])
    has_l = below.any(axis=1) & (peak - phi_0 >= min_contrast)
    k1 = np.argmax(below, axis=1)
    R_L = _crossing(r, ps, rows, k1 - 1, k1, lev_l, has_l)
    return BandEdges(R_T=R_T, R_L=R_L, W=R_L - R_T, peak=peak, r_peak=r[kp])


def _crossing(r, ps, rows, ka, kb, level, ok):
    """Radius where the profile crosses ``level`` between bins ka and kb (linear)."""
    K = r.size
    ka = np.clip(ka, 0, K - 1)
    kb = np.clip(kb, 0, K - 1)
    ya, yb = ps[rows, ka], ps[rows, kb]
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(yb != ya, (level - ya) / (yb - ya), 0.5)
    out = r[ka] + np.clip(f, 0.0, 1.0) * (r[kb] - r[ka])
    return np.where(ok, out, np.nan)


@dataclass
class Jamming:
    """Result of :func:`find_jamming`; times in tau."""

    jammed: bool
    reason: str                  # why not jammed ("" when jammed)
    phi_star: float | None
    t_star: float | None
    frame_star: int | None       # first frame with t >= t*
    rise_after: float | None     # peak rise over [t*, t_end] from a line fit
    t_star_upper_bound: bool = False
    t_knee: float | None = None  # the hinge's knee, t* candidate, also when not jammed


def find_jamming(t: np.ndarray, peak: np.ndarray, phi_0: float, *, tol: float = 0.02,
                 min_frames_after: int = 3, min_contrast: float = 0.05) -> Jamming:
    """phi* and t* from the peak series (hinge fit; see the module docstring).

    t : (F,) frame times, tau (> 0, increasing); peak : (F,) peak packing fraction.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(peak, dtype=float)
    ok = np.isfinite(y) & (t > 0)
    t, y = t[ok], y[ok]
    fidx = np.nonzero(ok)[0]
    if t.size < 2:
        return Jamming(False, "too short to reach jamming: fewer than 2 frames",
                       None, None, None, None)
    x = np.log(t)

    c, phi_star, s = _hinge(x, y)
    # Refit near the knee: the frames after the peak last stood below halfway between
    # phi_0 and the plateau, so that the shape of the early rise does not bias t*.
    half = phi_star - 0.5 * (phi_star - phi_0)
    below = np.nonzero(y < half)[0]
    start = int(below[-1]) + 1 if below.size else 0
    if s > 0 and 0 < start < y.size - 2:
        c2, phi2, s2 = _hinge(x[start:], y[start:])
        if s2 > 0:
            c, phi_star, s = c2, phi2, s2
    upper = False
    if s <= 0 or c <= x[0] or s * (c - x[0]) < tol:
        # No significant rise before the knee: flat from the first frame on (or falling).
        c, phi_star, upper = float(x[0]), float(np.median(y)), True
    t_star = float(np.exp(c))
    after = x >= c - 1e-12
    n_after = int(after.sum())
    rise = None
    rise_err = 0.0
    if n_after >= 2 and np.ptp(x[after]) > 0:
        if n_after >= 4:
            coef, cov = np.polyfit(x[after], y[after], 1, cov=True)
            rise_err = float(np.sqrt(max(cov[0, 0], 0.0)) * (x[-1] - c))
        else:
            coef = np.polyfit(x[after], y[after], 1)
        rise = float(coef[0] * (x[-1] - c))
        phi_star = float(np.mean(y[after]))
    frame_star = int(fidx[np.argmax(after)]) if n_after else None
    reason = ""
    if n_after < min_frames_after:
        reason = (f"too short to reach jamming: the peak packing fraction is still rising at "
                  f"the last frame (phi_p = {y[-1]:.3f} at t = {t[-1]:.4g})")
    elif rise is not None and rise >= tol and rise > 2.0 * rise_err:
        reason = (f"too short to reach jamming: the peak packing fraction rises by {rise:.3f} "
                  f"+- {rise_err:.3f} (tolerance {tol}) after the best saturation point, up to "
                  f"{y[-1]:.3f} at the last frame")
    elif phi_star - phi_0 < min_contrast:
        reason = (f"too short to reach jamming: no compaction band (peak {phi_star:.3f} vs "
                  f"undisturbed {phi_0:.3f})")
    if reason:
        return Jamming(False, reason, None, None, None, rise, t_knee=t_star)
    return Jamming(True, "", float(phi_star), t_star, frame_star, rise, upper, t_knee=t_star)


@dataclass
class Saturation:
    """Result of :func:`saturation_time`."""

    t_sat: float         # tau
    phi_late: float      # plateau: the mean peak over the last ``late`` of the run in ln t
    level: float         # phi_0 + level * (phi_late - phi_0), the crossed packing fraction


def saturation_time(t: np.ndarray, peak: np.ndarray, phi_0: float, *, level: float = 0.95,
                    late: float = 0.25) -> Saturation | None:
    """t_sat, the first time the monotone fit of the peak reaches ``level`` of its rise
    (module docstring). t : (F,) tau, increasing, > 0; peak : (F,) packing fraction.

    None with fewer than 4 finite frames, or when the plateau stands no higher than phi_0
    (no rise to measure). A series already at the level on its first frame gives that
    frame's time (an upper bound)."""
    if not 0.0 < level < 1.0 or not 0.0 < late <= 1.0:
        raise ValueError(f"saturation_time: level {level} and late {late} must lie in (0, 1)")
    t = np.asarray(t, dtype=float)
    y = np.asarray(peak, dtype=float)
    ok = np.isfinite(y) & (t > 0)
    t, y = t[ok], y[ok]
    if t.size < 4:
        return None
    x = np.log(t)
    phi_late = float(y[x >= x[-1] - late * (x[-1] - x[0])].mean())
    if phi_late <= phi_0:
        return None
    target = phi_0 + level * (phi_late - phi_0)
    # The fit's last value is the largest mean of a tail of the series, at least phi_late,
    # so the target is always reached.
    monotone = isotonic_regression(y).x
    k = int(np.argmax(monotone >= target))
    if k == 0:
        return Saturation(float(t[0]), phi_late, float(target))
    ya, yb = monotone[k - 1], monotone[k]
    f = (target - ya) / (yb - ya) if yb > ya else 1.0
    return Saturation(float(np.exp(x[k - 1] + f * (x[k] - x[k - 1]))), phi_late, float(target))


def _hinge(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares hinge y = b + s min(0, x - c); returns (c, b, s)."""

    def sse(c: float) -> tuple[float, float, float]:
        u = np.minimum(0.0, x - c)
        uu = u - u.mean()
        suu = float(uu @ uu)
        yy = y - y.mean()
        if suu <= 1e-300:
            return float(yy @ yy), float(y.mean()), 0.0
        s = float(uu @ yy) / suu
        b = float(y.mean() - s * u.mean())
        res = y - b - s * u
        return float(res @ res), b, s

    cands = np.concatenate([x, 0.5 * (x[1:] + x[:-1])])
    cands.sort()
    errs = np.array([sse(c)[0] for c in cands])
    j = int(np.argmin(errs))
    lo = cands[max(j - 1, 0)]
    hi = cands[min(j + 1, cands.size - 1)]
    c = float(cands[j])
    if hi > lo:
        res = optimize.minimize_scalar(lambda v: sse(v)[0], bounds=(lo, hi), method="bounded",
                                       options={"xatol": 1e-6})
        if res.fun <= errs[j]:
            c = float(res.x)
    _, b, s = sse(c)
    return c, b, s


@dataclass
class PowerLaw:
    """X = prefactor * t**exponent, fitted in log-log; stderr of the exponent."""

    exponent: float
    stderr: float
    prefactor: float
    n_points: int
    t_min: float
    t_max: float

    def as_dict(self) -> dict[str, float]:
        return {"exponent": self.exponent, "stderr": self.stderr,
                "prefactor": self.prefactor, "n_points": self.n_points,
                "t_min": self.t_min, "t_max": self.t_max}


def fit_power_law(t: np.ndarray, x: np.ndarray, t_min: float = 0.0) -> PowerLaw | None:
    """Least-squares fit of ln x = ln A + beta ln t over finite points with t >= t_min.

    Returns None with fewer than 3 usable points.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(t) & np.isfinite(x) & (t > 0) & (x > 0) & (t >= t_min)
    n = int(ok.sum())
    if n < 3:
        return None
    lt, lx = np.log(t[ok]), np.log(x[ok])
    if np.ptp(lt) == 0:
        return None
    m = lt.mean()
    sxx = float(((lt - m) ** 2).sum())
    beta = float(((lt - m) * (lx - lx.mean())).sum() / sxx)
    lnA = float(lx.mean() - beta * m)
    res = lx - lnA - beta * lt
    stderr = float(np.sqrt((res @ res) / (n - 2) / sxx)) if n > 2 else float("nan")
    return PowerLaw(beta, stderr, float(np.exp(lnA)), n, float(t[ok].min()), float(t[ok].max()))


def interp_at(t: np.ndarray, x: np.ndarray, t0: float) -> float | None:
    """x(t0) by linear interpolation over the finite points; None outside their range."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    if not ok.any() or t0 < t[ok][0] or t0 > t[ok][-1]:
        return None
    return float(np.interp(t0, t[ok], x[ok]))
