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
- phi* and t* (the end of the peak's last rise): with x = ln t, the local slope
  g(x) = d phi_p / d ln t is the least-squares slope of the peak over the frames within
  ``window`` (default 0.35, a factor 1.42 in t) of each frame, where that window lies
  inside the series and holds at least 3 frames (elsewhere undefined). The rise rate is
  the largest g. The threshold is the larger of ``still`` (default 1/4) of the rise rate
  and tol / (2 window) (tol, default 0.02: a rise smaller than tol across one window is no
  rise). The peak rises where g exceeds the threshold by more than twice g's standard
  error (sigma / sqrt(S_xx) of its window, sigma the robust scatter, 1.4826 times the
  median absolute residual, of the frames about their local lines), so that a bump of
  noise on a plateau is no new rise. The last rise ends where g last falls through that
  level (linear between frames). t* is the knee of the hinge (slope s_pre before the
  knee, s_late after it) whose local slope falls through the level there: for frames
  evenly spaced in ln t that knee lies a * window from the end of the rise, a the root in
  [-1, 1] of 1/3 + a/2 - a^3/6 = 2 rho / 3, rho = (level - s_late) / (s_pre - s_late),
  s_pre the last rise's largest g and s_late the median g after it (at least 0); a sharp
  knee is thereby found where it is. A rise that pauses (a shoulder) and resumes is not
  over: t* is where the peak stops rising for good, so extending a run moves t* only when
  the peak rises again.
  phi* is the mean peak from t* on (not the value at t* of a line: t* may fall on one of two
  shoulders of the rise, and the mean moves less between them). The late line is the
  least-squares line of the peak against ln t over [t*, t_end]: the creep is its slope
  (``creep``, and ``creep_ratio`` = creep / rise rate) and ``rise_after`` its rise over
  [t*, t_end].
  The run has jammed when the last rise ends inside the frames g is defined on (so that
  at least one window half-width of frames, a factor 1.42 in t, follows it), at least
  ``min_frames_after`` (default 3) frames lie at or after t*, the late line's slope plus
  its standard error is below ``creep_max`` (default 1/4) of the rise rate (else the peak
  may not have stopped rising: a steady rise seen through noise can show a stretch of small local
  slopes) and phi* stands at least ``min_contrast`` above phi_0. When g never exceeds the
  threshold the peak is flat from the first frame on: t* is then the first frame's time
  and only an upper bound (``t_star_upper_bound``); with too few frames for a single
  window the series is flat when its straight-line rise over the run is below tol.
  The uncertainty of t* is the 16th to 84th percentile (``t_star_lo``, ``t_star_hi``) of t*
  over ``n_boot`` (200) bootstrap resamplings of the frames (each frame weighted by the
  number of times it is drawn; seeded: reproducible). The knee is kept as ``t_knee`` when
  the run has not jammed for want of frames after it, of contrast, or because the late
  line rises too fast; it is None when the peak still rises at the end.
- Saturation time t_sat (a second estimate of t*; :func:`saturation_time`): the first
  time the monotone (isotonic, non-decreasing in t) least-squares fit of the peak series
  reaches phi_0 + ``level`` (phi_late - phi_0), default level 0.95, where phi_late is the
  mean peak over the last ``late`` (default 1/4) of the run in ln t; linear in ln t between
  frames. It uses every frame through the monotone fit and one plateau mean over many
  frames, but that mean, and t_sat with it, moves later when the peak creeps and the run
  is extended (t* does not). For a rise linear in ln t from t_0 to a flat plateau at t_j
  it is t_0 (t_j / t_0)^level; for phi_0 + D (1 - exp(-t / tau)) it is
  tau ln(1 / (1 - level)).
- R* = R_T(t*) and W* = W(t*), interpolated linearly in t between frames.
- Scaling exponents: least-squares fit of ln X = ln A + beta ln t over the frames with
  t >= fit_from * t* (default 0.4 t*), for X = R_L, R_T, W and the surfactant front R_s;
  beta's uncertainty is the standard error of the slope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import isotonic_regression
from scipy.ndimage import uniform_filter1d

__all__ = ["BandEdges", "band_edges", "Jamming", "find_jamming", "local_slopes", "Saturation",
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
    """Result of :func:`find_jamming`; times in tau, slopes d(phi_p)/d(ln t)."""

    jammed: bool
    reason: str                  # why not jammed ("" when jammed)
    phi_star: float | None
    t_star: float | None
    frame_star: int | None       # first frame with t >= t*
    rise_after: float | None     # the late line's rise over [t*, t_end] (the creep)
    t_star_upper_bound: bool = False
    t_knee: float | None = None  # the knee, t* candidate, also when not jammed
    t_star_lo: float | None = None   # 68% bootstrap interval of t* (over frames)
    t_star_hi: float | None = None
    rise_rate: float | None = None   # steepest local slope of the peak
    creep: float | None = None       # slope of the late line over [t*, t_end]
    creep_ratio: float | None = None  # creep / rise_rate


def local_slopes(x: np.ndarray, y: np.ndarray, half_width: float,
                 weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares slope of y against x over the frames within ``half_width`` of each
    frame (weighted: the bootstrap's frame counts), and its standard error from the frames'
    scatter about their local lines (sigma: 1.4826 times the median absolute residual over
    the frames of positive weight). Both NaN where the window reaches beyond the series or
    holds fewer than 3 frames of positive weight. x increasing."""
    w = np.ones(x.size) if weights is None else np.asarray(weights, dtype=float)
    xc = x - x.mean()

    def cum(v):
        return np.concatenate([[0.0], np.cumsum(v)])

    eps = 1e-9 * max(1.0, float(np.ptp(x)))
    lo = np.searchsorted(x, x - half_width - eps, "left")
    hi = np.searchsorted(x, x + half_width + eps, "right")
    s0, s1, s2, sy, sxy = (c[hi] - c[lo] for c in
                           (cum(w), cum(w * xc), cum(w * xc * xc), cum(w * y), cum(w * xc * y)))
    held = cum(w > 0)
    den = s0 * s2 - s1 * s1
    with np.errstate(invalid="ignore", divide="ignore"):
        g = (s0 * sxy - s1 * sy) / den
        sxx = den / s0
        resid = y - (sy - g * s1) / s0 - g * xc
    full = (x - half_width >= x[0] - eps) & (x + half_width <= x[-1] + eps)
    bad = ~full | (held[hi] - held[lo] < 3) | ~(den > 1e-12 * s0 * s0 * half_width ** 2)
    g[bad] = np.nan
    used = ~bad & (w > 0)
    sigma = 1.4826 * float(np.median(np.abs(resid[used]))) if used.any() else np.nan
    with np.errstate(invalid="ignore", divide="ignore"):
        se = sigma / np.sqrt(sxx)
    se[bad] = np.nan
    return g, se


def _knee_offset(rho: float) -> float:
    """Where a hinge's knee lies, in window half-widths from the point where the local
    slope (a least-squares line over a window of half-width 1 and uniform frames) has
    fallen to the fraction ``rho`` of the way from the late slope to the early one:
    the root in [-1, 1] of 1/3 + a/2 - a^3/6 = 2 rho / 3 (negative for rho < 1/2)."""
    rho = min(max(rho, 0.0), 1.0)
    roots = np.roots([-1.0 / 6.0, 0.0, 0.5, 1.0 / 3.0 - 2.0 * rho / 3.0])
    real = roots[np.abs(roots.imag) < 1e-9].real
    return float(real[(real >= -1 - 1e-9) & (real <= 1 + 1e-9)][0])


@dataclass
class _Knee:
    kind: str                    # "knee"; "flat" (no rise); "rising" (no end of the rise);
    #                              "short" (no window fits in the series)
    x: float | None = None       # ln t*; for "rising", the last time with a full window
    rise_rate: float | None = None


def _find_knee(x: np.ndarray, y: np.ndarray, half_width: float, still: float, tol: float,
               weights: np.ndarray | None = None) -> _Knee:
    """The end of the peak's last rise (module docstring), from its local slopes."""
    g, se = local_slopes(x, y, half_width, weights)
    ok = np.isfinite(g)
    if not ok.any():
        return _Knee("short")
    rate = float(np.max(g[ok]))
    threshold = max(still * rate, tol / (2.0 * half_width))
    level = threshold + 2.0 * se
    rising = ok & (g > level)
    if not rising.any():
        return _Knee("flat", rise_rate=rate)
    last = int(np.nonzero(rising)[0][-1])
    later = np.nonzero(ok & (np.arange(x.size) > last))[0]
    if not later.size:
        return _Knee("rising", float(x[ok][-1]), rate)
    nxt = int(later[0])
    qa, qb = g[last] - level[last], g[nxt] - level[nxt]
    f = qa / (qa - qb)
    x_end = x[last] + f * (x[nxt] - x[last])
    level_end = level[last] + f * (level[nxt] - level[last])
    # The slope of the last rise (its steepest, the early slope of a sharp knee) and the
    # creep after it.
    first = last
    while first > 0 and not (ok[first - 1] and not rising[first - 1]):
        first -= 1
    s_pre = float(np.nanmax(g[first:last + 1]))
    s_late = max(float(np.median(g[later])), 0.0)
    rho = (level_end - s_late) / (s_pre - s_late) if s_pre > s_late else 0.5
    x_knee = x_end + _knee_offset(rho) * half_width
    return _Knee("knee", float(max(x_knee, x[0])), rate)


def _settled_knee(knee: _Knee, t: np.ndarray, x: np.ndarray, y: np.ndarray, window: float,
                  tol: float) -> tuple[_Knee, bool] | Jamming:
    """The knee to take t* from and whether t* is an upper bound (no rise seen: the first
    frame); or the not-jammed result when the series cannot tell (too short, still rising)."""
    if knee.kind == "short":
        # Too few frames (or too short in ln t) for one window: flat when the whole series
        # rises by less than tol, else undecided.
        if np.ptp(x) > 0 and abs(np.polyfit(x, y, 1)[0]) * np.ptp(x) < tol:
            return _Knee("knee", float(x[0])), True
        return Jamming(False, f"too short to reach jamming: {t.size} frames over a factor "
                       f"{t[-1] / t[0]:.3g} in t, too few to tell a plateau from a rise "
                       f"(window: a factor {np.exp(2 * window):.3g})", None, None, None, None)
    if knee.kind == "flat":
        return _Knee("knee", float(x[0]), knee.rise_rate), True
    if knee.kind == "rising":
        return Jamming(False, f"too short to reach jamming: the peak packing fraction still "
                       f"rises at t = {np.exp(knee.x):.4g}, the last time with a whole window "
                       f"of frames about it (phi_p = {y[-1]:.3f} at the last frame, "
                       f"t = {t[-1]:.4g})", None, None, None, None, rise_rate=knee.rise_rate)
    return knee, False


def _late_line(x: np.ndarray, y: np.ndarray, c: float
               ) -> tuple[float, float | None, float, float | None]:
    """The peak from ln t* = ``c`` on: (phi*, the creep (slope per e-fold of t, None with
    fewer than 2 frames), its standard error (0 with fewer than 4), the rise to the end)."""
    after = x >= c - 1e-12
    n_after = int(after.sum())
    phi_star = float(np.mean(y[after])) if n_after else float(y[-1])
    if not (n_after >= 2 and np.ptp(x[after]) > 0):
        return phi_star, None, 0.0, None
    creep_err = 0.0
    if n_after >= 4:
        (slope, _), cov = np.polyfit(x[after] - c, y[after], 1, cov=True)
        creep_err = float(np.sqrt(max(cov[0, 0], 0.0)))
    else:
        slope, _ = np.polyfit(x[after] - c, y[after], 1)
    return phi_star, float(slope), creep_err, float(slope) * float(x[-1] - c)


def _knee_interval(x: np.ndarray, y: np.ndarray, window: float, still: float, tol: float,
                   n_boot: int, seed: int) -> tuple[float | None, float | None]:
    """t*'s 68% interval (tau) over ``n_boot`` bootstrap resamplings of the frames."""
    rng = np.random.default_rng(seed)
    draws = rng.multinomial(x.size, np.full(x.size, 1.0 / x.size), size=n_boot)
    knees = [k.x for k in (_find_knee(x, y, window, still, tol, w) for w in draws)
             if k.kind == "knee"]
    if not knees:
        return None, None
    lo, hi = (float(np.exp(v)) for v in np.percentile(knees, [16, 84]))
    return lo, hi


def find_jamming(t: np.ndarray, peak: np.ndarray, phi_0: float, *, tol: float = 0.02,
                 min_frames_after: int = 3, min_contrast: float = 0.05,
                 window: float = 0.35, still: float = 0.25, creep_max: float = 0.25,
                 n_boot: int = 200, seed: int = 0) -> Jamming:
    """phi* and t* from the peak series (the end of its last rise; module docstring).

    t : (F,) frame times, tau (> 0, increasing); peak : (F,) peak packing fraction.
    window: half-width of the local slopes' window in ln t; still: the peak still rises
    where its local slope exceeds this fraction of its steepest; creep_max: the run has not
    jammed when the creep after t* reaches this fraction of the steepest slope; tol: the
    smallest rise of the peak across a window that counts; n_boot bootstrap series (seeded by ``seed``, so
    that the result is reproducible) give t*'s interval.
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
    settled = _settled_knee(_find_knee(x, y, window, still, tol), t, x, y, window, tol)
    if isinstance(settled, Jamming):
        return settled
    knee, upper = settled
    c = knee.x
    t_star = float(np.exp(c))
    after = x >= c - 1e-12
    n_after = int(after.sum())
    phi_star, creep, creep_err, rise = _late_line(x, y, c)
    lo, hi = (_knee_interval(x, y, window, still, tol, n_boot, seed)
              if not upper and n_boot > 0 else (None, None))
    rate = knee.rise_rate
    ratio = creep / rate if creep is not None and rate else None
    frame_star = int(fidx[np.argmax(after)]) if n_after else None
    reason = ""
    if n_after < min_frames_after:
        reason = (f"too short to reach jamming: {n_after} frames after the end of the rise at "
                  f"t = {t_star:.4g} (at least {min_frames_after} needed)")
    elif not upper and creep is not None and rate and creep + creep_err >= creep_max * rate:
        reason = (f"too short to reach jamming: the peak packing fraction may still rise after "
                  f"t = {t_star:.4g}, by {creep:.3g} +- {creep_err:.3g} per e-fold of t "
                  f"({ratio:.2f} of its steepest rise; below {creep_max} needed), up to "
                  f"{y[-1]:.3f} at the last frame")
    elif phi_star - phi_0 < min_contrast:
        reason = (f"too short to reach jamming: no compaction band (peak {phi_star:.3f} vs "
                  f"undisturbed {phi_0:.3f})")
    extra = dict(t_knee=t_star, t_star_lo=lo, t_star_hi=hi, rise_rate=rate, creep=creep,
                 creep_ratio=ratio)
    if reason:
        return Jamming(False, reason, None, None, None, rise, **extra)
    return Jamming(True, "", phi_star, t_star, frame_star, rise, upper, **extra)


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
