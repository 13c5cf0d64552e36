"""The paper's claims, each measured on a study's runs and given a verdict by a stated rule.

A claim is checked in every group of runs (one dgamma, :class:`~.runs.Group`) and its
verdict is the strictest of the groups': "does not hold" when one group fails it, "holds"
when every group holds it, "cannot tell at this size" when a group measured it but its
runs cannot decide, otherwise "not measured at this size". The rules (docs/reproduce.md):

- Tolerance rules (exponents, phi*, alpha, ...): a per-run value's mean over the group's
  runs, with its standard error SE = std(ddof 1) / sqrt(n), against an interval
  [lo, hi]: it *holds* when mean +- 2 SE lies inside, it *does not hold* when mean +- 2 SE
  lies wholly outside, it *cannot tell at this size* when mean +- 2 SE straddles a bound,
  and it is *not measured at this size* when fewer than ``min_runs`` runs have the value.
  A fitted value (a slope, C2) is tested the same way with the fit's standard error. The
  reason given beside a verdict says what the rule found (the interval and the bound).
- Monotone decrease with phi_init: Spearman's rho over the individual runs, and the means
  at consecutive phi_init values; it *holds* when rho < 0 with p < ``p_value`` and no
  step up exceeds 2 combined SE (sqrt(SE_1^2 + SE_2^2); a single run has SE 0), it *does
  not hold* when a step up exceeds that or rho > 0 with p < ``p_value``, it cannot tell
  when there is no significant trend; needs three phi_init values.
- A claim made of two rules (the C2 row: a slope and a prefactor) gives each rule's
  verdict and reason, so that the rule that failed is named.

Every per-run value comes from the run's analysis.json (:mod:`raftan.analysis`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from ..io import PHI_RCP
from ..sweep.study import fit_c2
from .runs import DGAMMA_KEY, Group, Run
from ..sweep.report_settings import ReportSettings

__all__ = ["HOLDS", "FAILS", "UNDECIDED", "UNMEASURED", "VERDICTS", "Estimate", "Check", "Claim",
           "combine", "interval_verdict", "monotone_decrease", "evaluate", "CLAIMS"]

HOLDS = "holds"
FAILS = "does not hold"
UNDECIDED = "cannot tell at this size"     # measured; mean +- 2 SE straddles a bound
UNMEASURED = "not measured at this size"   # too few runs (or phi_init values) to measure
VERDICTS = (HOLDS, FAILS, UNDECIDED, UNMEASURED)


@dataclass(frozen=True)
class Estimate:
    """A mean with its standard error (None for one value) over ``n`` values."""

    mean: float
    se: float | None
    n: int

    @classmethod
    def of(cls, values: Iterable[float | None]) -> "Estimate | None":
        v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
        if v.size == 0:
            return None
        se = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else None
        return cls(float(v.mean()), se, int(v.size))

    def text(self, unit: str = "") -> str:
        return with_error(self.mean, self.se, unit)


def with_error(mean: float, se: float | None, unit: str = "") -> str:
    """``mean ± se`` with the digits the error allows: the error to one significant digit
    (two when it starts with 1) and the mean to the same place (0.761 ± 0.002, 18.8 ± 1.4,
    20 ± 2); without an error the mean to 3 significant digits, and an error below 1e-4 of
    the mean (none to speak of: a fit through exact values) as ± 0."""
    if se is None or not (math.isfinite(se) and math.isfinite(mean)):
        return f"{mean:.3g}" + ("" if se is None else f" ± {se:.3g}") + unit
    if se <= 1e-4 * abs(mean) or se == 0:
        return f"{mean:.3g} ± 0{unit}"
    exp = math.floor(math.log10(se))
    places = (1 if se / 10 ** exp < 2 else 0) - exp
    digits = max(places, 0)
    return f"{round(mean, places):.{digits}f} ± {round(se, places):.{digits}f}{unit}"


@dataclass(frozen=True)
class Check:
    """One group's part of a claim: what was measured there, its verdict, why it is not
    measured (when so) and the runs used."""

    label: str
    measured: str
    verdict: str
    why: str = ""
    runs: tuple[str, ...] = ()


@dataclass
class Claim:
    """One row of the report: the claim in a line, the paper's figure or statement, the
    verdict rule and the checks of every group."""

    key: str
    claim: str
    paper: str
    rule: str
    checks: list[Check] = field(default_factory=list)

    @property
    def verdict(self) -> str:
        return combine(c.verdict for c in self.checks)

    @property
    def runs(self) -> list[str]:
        return sorted({r for c in self.checks for r in c.runs})


def combine(verdicts: Iterable[str]) -> str:
    """The strictest verdict: any "does not hold" wins, "holds" needs every part, a part
    measured but undecided makes the whole undecided."""
    v = list(verdicts)
    if FAILS in v:
        return FAILS
    if v and all(x == HOLDS for x in v):
        return HOLDS
    return UNDECIDED if UNDECIDED in v else UNMEASURED


def interval_verdict(est: Estimate | None, lo: float, hi: float,
                     min_n: int) -> tuple[str, str]:
    """(verdict, why) of the tolerance rule: mean +- 2 SE inside [lo, hi], outside, or
    straddling a bound (module docstring)."""
    if est is None or est.n < min_n:
        return UNMEASURED, (f"{_runs_text(0 if est is None else est.n)} with a value "
                            f"(need {min_n})")
    half = 2.0 * (est.se or 0.0)
    a, b = est.mean - half, est.mean + half
    found = f"mean ± 2 SE = {a:.3g} to {b:.3g}"
    if lo <= a and b <= hi:
        return HOLDS, ""
    if b < lo:
        return FAILS, f"{found}, wholly below {lo:.3g}"
    if a > hi:
        return FAILS, f"{found}, wholly above {hi:.3g}"
    bound = lo if a < lo else hi
    return UNDECIDED, f"{found} straddles the bound {bound:.3g}: these runs cannot tell"


def monotone_decrease(x: Sequence[float], y: Sequence[float], p_value: float
                      ) -> tuple[str, str, str]:
    """(verdict, measured, why) of the monotone-decrease rule for values ``y`` of runs at
    ``x`` (module docstring)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    xs = np.unique(x)
    means = [Estimate.of(y[x == v]) for v in xs]
    trend = ", ".join(f"{v:g}: {m.text()}" for v, m in zip(xs, means))
    if xs.size < 3:
        return UNMEASURED, trend, f"values at {xs.size} phi_init (need 3)"
    with warnings.catch_warnings():
        # Constant values: rho is NaN, reported below as no trend rather than warned about.
        warnings.simplefilter("ignore", stats.ConstantInputWarning)
        rho, p = stats.spearmanr(x, y)
    measured = f"Spearman ρ = {rho:.2f} (p = {p:.2g}); means at φ_init {trend}"
    if not math.isfinite(rho):
        return UNDECIDED, f"the same value at every φ_init; means {trend}", "no trend"
    for (x0, m0), (x1, m1) in zip(zip(xs, means), zip(xs[1:], means[1:])):
        if m1.mean - m0.mean > 2.0 * math.hypot(m0.se or 0.0, m1.se or 0.0):
            return FAILS, measured, f"rises from φ_init {x0:g} to {x1:g} by more than 2 SE"
    if rho < 0 and p < p_value:
        return HOLDS, measured, ""
    if rho > 0 and p < p_value:
        return FAILS, measured, ""
    return UNDECIDED, measured, f"no significant trend (p >= {p_value:g})"


# ------------------------------------------------------------------ per-run values
def exponent_of(q: str, s: ReportSettings) -> Callable[[Run], float | None]:
    """The fitted exponent of R_L, R_T or W when its fit spans ``min_fit_decades``."""
    def value(run: Run) -> float | None:
        fit = run.results.fits.get(q) if run.jammed else None
        if not fit or not fit.t_min or not fit.t_max:
            return None
        if math.log10(fit.t_max / fit.t_min) < s.min_fit_decades:
            return None
        return float(fit.exponent)
    return value


def column_value(name: str) -> Callable[[Run], float | None]:
    """A jammed run's value of the registered column ``name`` (raftan.measures)."""
    return lambda run: run.value(name) if run.jammed else None


crack_count = column_value("N")
n_over_strain = column_value("N_over_N_strain")


def new_crack_fraction(s: ReportSettings) -> Callable[[Run], float | None]:
    """(N_final - N(t*)) / N_final from the count series ``s.n_series``."""
    def value(run: Run) -> float | None:
        series = run.results.value(f"cracks.{s.n_series}") if run.jammed else None
        if not series or not series[-1]:
            return None
        return (float(series[-1]) - float(series[0])) / float(series[-1])
    return value


def mean_depth(run: Run) -> float | None:
    """Mean depth (tip radius - R_T, d) of the cracks of the alpha frame."""
    depths = [c.get("depth") for c in run.results.value("alpha.cracks") or []]
    depths = [d for d in depths if isinstance(d, (int, float))]
    return float(np.mean(depths)) if run.jammed and depths else None


def _values(runs: Sequence[Run], f: Callable[[Run], float | None]
            ) -> tuple[list[Run], list[float]]:
    used = [(r, f(r)) for r in runs]
    used = [(r, v) for r, v in used if v is not None and math.isfinite(v)]
    return [r for r, _ in used], [v for _, v in used]


def _names(runs: Iterable[Run]) -> tuple[str, ...]:
    return tuple(r.name for r in runs)


def _runs_text(n: int) -> str:
    return f"{n} run" + ("" if n == 1 else "s")


# ------------------------------------------------------------------ checks
def tolerance_check(group: Group, f: Callable[[Run], float | None], lo: float, hi: float,
                    s: ReportSettings, unit: str = "", extra: str = "") -> Check:
    used, vals = _values(group.runs, f)
    est = Estimate.of(vals)
    verdict, why = interval_verdict(est, lo, hi, s.min_runs)
    measured = ("-" if est is None else est.text(unit)) + f" ({_runs_text(len(used))}"
    measured += f"{extra})"
    return Check(group.label, measured, verdict, why, _names(used))


def monotone_check(group: Group, f: Callable[[Run], float | None],
                   s: ReportSettings) -> Check:
    used, vals = _values(group.runs, f)
    verdict, measured, why = monotone_decrease([r.phi_init for r in used], vals, s.p_value)
    return Check(group.label, f"{measured} ({_runs_text(len(used))})", verdict, why,
                 _names(used))


def w_star_check(group: Group, s: ReportSettings) -> Check:
    """Relative change of W* across the phi_init range from a straight-line fit."""
    used, vals = _values(group.runs, column_value("W_star"))
    x = np.array([r.phi_init for r in used])
    if np.unique(x).size < 3:
        return Check(group.label, f"{_runs_text(len(used))}", UNMEASURED,
                     f"W* at {np.unique(x).size} phi_init (need 3)", _names(used))
    fit = stats.linregress(x, vals)
    span, mean = float(x.max() - x.min()), float(np.mean(vals))
    est = Estimate(fit.slope * span / mean, fit.stderr * span / mean, len(used))
    verdict, why = interval_verdict(est, -s.w_star_change, s.w_star_change, s.min_runs)
    measured = (f"W* = {mean:.3g} d on average; change across φ_init {x.min():g} to "
                f"{x.max():g}: {100 * est.mean:+.0f} ± {100 * est.se:.0f} % "
                f"({_runs_text(len(used))})")
    return Check(group.label, measured, verdict, why, _names(used))


def n_mass_check(group: Group, s: ReportSettings) -> Check:
    """d ln N / d ln phi_init near -1 and C2 of order one."""
    used, vals = _values(group.runs, crack_count)
    used = [r for r, v in zip(used, vals) if v > 0]
    n = np.array([v for v in vals if v > 0])
    x = np.array([r.phi_init for r in used])
    if np.unique(x).size < 3:
        return Check(group.label, f"{_runs_text(len(used))} with N > 0", UNMEASURED,
                     f"N at {np.unique(x).size} phi_init (need 3)", _names(used))
    phi_rcp = float(used[0].row.get("surfactant.phi_rcp") or PHI_RCP)
    slope = stats.linregress(np.log(x), np.log(n))
    c2, c2_err = fit_c2(x, n, phi_rcp)
    v_slope, why_s = interval_verdict(Estimate(slope.slope, slope.stderr, len(used)),
                                      -1.0 - s.n_mass_slope_tol, -1.0 + s.n_mass_slope_tol,
                                      s.min_runs)
    v_c2, why_c = interval_verdict(Estimate(c2, c2_err, len(used)), 1.0 / s.c2_factor,
                                   s.c2_factor, s.min_runs)
    measured = (f"d ln N / d ln φ_init = {with_error(slope.slope, slope.stderr)}, "
                f"C2 = {with_error(c2, c2_err)} ({_runs_text(len(used))})")
    verdict = combine([v_slope, v_c2])
    why = "" if verdict == HOLDS else "; ".join(
        f"{name}: {v}" + (f", {w}" if w else "")
        for name, v, w in (("slope", v_slope, why_s), ("C2", v_c2, why_c)))
    return Check(group.label, measured, verdict, why, _names(used))


def n_mass_star_check(group: Group, s: ReportSettings) -> Check:
    """C2* of N = C2* 4 pi phi*/phi_init, each run's own phi* in place of phi_RCP."""
    runs = [r for r in group.runs if (crack_count(r) or 0) > 0
            and (column_value("phi_star")(r) or 0) > 0]
    if len(runs) < 2:
        return Check(group.label, f"{_runs_text(len(runs))} with N > 0 and φ*", UNMEASURED,
                     f"{_runs_text(len(runs))} with N and φ* (need {max(2, s.min_runs)})",
                     _names(runs))
    n = np.array([crack_count(r) for r in runs])
    phi_star = np.array([column_value("phi_star")(r) for r in runs])
    # fit_c2's 4 pi phi_rcp / phi_init with phi_rcp = 1 and phi_init / phi* per run.
    c2, c2_err = fit_c2(np.array([r.phi_init for r in runs]) / phi_star, n, 1.0)
    verdict, why = interval_verdict(Estimate(c2, c2_err, len(runs)), 1.0 / s.c2_factor,
                                    s.c2_factor, s.min_runs)
    measured = (f"C2* = {with_error(c2, c2_err)}, φ* = {phi_star.mean():.3f} on average "
                f"({_runs_text(len(runs))})")
    return Check(group.label, measured, verdict, why, _names(runs))


def depth_checks(groups: Sequence[Group], s: ReportSettings) -> list[Check]:
    """Mean crack depth at the largest dgamma minus that at the smallest, paired by
    phi_init, for groups that differ in dgamma only."""
    families: dict[tuple, list[Group]] = {}
    for g in groups:
        others = tuple(sorted((k, v) for k, v in g.params.items() if k != DGAMMA_KEY))
        families.setdefault(others, []).append(g)
    checks = []
    for others, members in families.items():
        label = ", ".join(f"{k.partition('.')[2]} = {v}" for k, v in others) or "all runs"
        if len({g.dgamma for g in members}) < 2:
            checks.append(Check(label, "one Δγ", UNMEASURED, "the study has one Δγ"))
            continue
        lo, hi = min(members, key=lambda g: g.dgamma), max(members, key=lambda g: g.dgamma)
        diffs, used = [], []
        for phi in sorted({r.phi_init for r in lo.runs} & {r.phi_init for r in hi.runs}):
            a_runs, a = _values([r for r in lo.runs if r.phi_init == phi], mean_depth)
            b_runs, b = _values([r for r in hi.runs if r.phi_init == phi], mean_depth)
            if a and b:
                diffs.append(float(np.mean(b) - np.mean(a)))
                used += a_runs + b_runs
        est = Estimate.of(diffs)
        verdict, why = interval_verdict(est, -math.inf, 0.0, s.min_runs)
        if est is not None and est.n < s.min_runs:
            why = f"{est.n} φ_init with depths at both Δγ (need {s.min_runs})"
        measured = (f"depth(Δγ = {hi.dgamma:g}) − depth(Δγ = {lo.dgamma:g}) = "
                    + ("-" if est is None else est.text(" d"))
                    + f" over {len(diffs)} φ_init ({_runs_text(len(used))})")
        checks.append(Check(label, measured, verdict, why, _names(used)))
    return checks


# ------------------------------------------------------------------ the claims
def _exponent_claim(q: str, name: str, s: ReportSettings, groups: Sequence[Group]) -> Claim:
    return Claim(
        f"exponent_{q}", f"{name} grows as t^(3/4)",
        "Fig. 2b: R_L, R_T and W against t on log-log axes follow t^(3/4)",
        f"exponent of the power-law fit over t >= fit_from t* (analysis), runs whose fit "
        f"spans >= {s.min_fit_decades:g} decade: mean ± 2 SE within "
        f"[{0.75 - s.exponent_tol:g}, {0.75 + s.exponent_tol:g}]",
        [tolerance_check(g, exponent_of(q, s), 0.75 - s.exponent_tol, 0.75 + s.exponent_tol,
                         s) for g in groups])


def _jammed_extra(g: Group) -> str:
    done = [r for r in g.runs if r.finished]
    return f"; {sum(r.jammed for r in done)} of {len(done)} finished runs jammed"


def _band_claims(groups: Sequence[Group], s: ReportSettings, phi_rcp: float) -> list[Claim]:
    """phi* near phi_RCP; N and R* falling with phi_init; W* flat."""
    return [
        Claim("phi_star", f"the peak of φ_θ saturates at φ* close to φ_RCP = {phi_rcp:g}",
              "Fig. 2a: the peak packing fraction saturates (jamming) near random close "
              "packing",
              f"φ* of the jammed runs: mean ± 2 SE within [{phi_rcp - s.phi_star_tol:g}, "
              f"{phi_rcp + s.phi_star_tol:g}]",
              [tolerance_check(g, column_value("phi_star"), phi_rcp - s.phi_star_tol,
                               phi_rcp + s.phi_star_tol, s,
                               extra=_jammed_extra(g)) for g in groups]),
        Claim("N_monotone", "N falls monotonically with φ_init",
              "Fig. 2c: the crack count decreases as φ_init grows",
              f"monotone decrease: Spearman ρ < 0 with p < {s.p_value:g} over the runs and "
              f"no step up between consecutive φ_init beyond 2 combined SE",
              [monotone_check(g, crack_count, s) for g in groups]),
        Claim("R_star_monotone", "R* falls monotonically with φ_init",
              "text and Fig. 2c: the hole radius at jamming decreases as φ_init grows",
              f"as for N: Spearman ρ < 0 with p < {s.p_value:g}, no significant step up",
              [monotone_check(g, column_value("R_star"), s) for g in groups]),
        Claim("W_star_flat", "W* does not depend on φ_init",
              "Fig. 2c inset: W*/d is independent of φ_init",
              f"straight-line fit of W* against φ_init: its change across the studied range, "
              f"relative to the mean W*, within ±{100 * s.w_star_change:.0f} % (± 2 SE)",
              [w_star_check(g, s) for g in groups]),
    ]


def _count_claims(groups: Sequence[Group], s: ReportSettings) -> list[Claim]:
    """N against the strain-relief and mass-conservation predictions; no new cracks."""
    f = s.n_strain_factor
    return [
        Claim("N_strain", "N ~ 2π R*/W*",
              "Fig. 2c: N follows 2π R*/W* (strain relief over the band width)",
              f"N / (2π R*/W*) per run: mean ± 2 SE within [{1 / f:.3g}, {f:g}]",
              [tolerance_check(g, n_over_strain, 1.0 / f, f, s) for g in groups]),
        Claim("N_mass", "N ~ C2 4π φ_RCP/φ_init, C2 fitted",
              "Fig. 2c / 4d: N = C2 4π φ_RCP/φ_init with C2 of order one",
              f"least-squares slope of ln N against ln φ_init within "
              f"[{-1 - s.n_mass_slope_tol:g}, {-1 + s.n_mass_slope_tol:g}] and the fitted C2 "
              f"within [{1 / s.c2_factor:.3g}, {s.c2_factor:g}] (each ± 2 SE of its fit)",
              [n_mass_check(g, s) for g in groups]),
        Claim("N_mass_star", "N ~ 4π φ*/φ_init, with the measured φ*",
              "text: mass conservation gives N ~ 4π φ_RCP/φ_init, φ_RCP standing in for "
              "the band's packing",
              f"least-squares C2* of N = C2* 4π φ*/φ_init through the origin (each run's φ*) "
              f"within [{1 / s.c2_factor:.3g}, {s.c2_factor:g}] (± 2 SE of the fit)",
              [n_mass_star_check(g, s) for g in groups]),
        Claim("no_new_cracks", "no new cracks after t*",
              "text: the cracks form at t*, almost never a new one later",
              f"share of the final cracks born after t*, (N_final − N(t*)) / N_final "
              f"(count series cracks.{s.n_series}): mean + 2 SE <= "
              f"{s.new_crack_fraction:g}",
              [tolerance_check(g, new_crack_fraction(s), -math.inf, s.new_crack_fraction, s)
               for g in groups]),
    ]


def _alpha_claims(groups: Sequence[Group], s: ReportSettings) -> list[Claim]:
    """alpha's mean and spread against the paper's; depth against dgamma."""
    alpha_hi = s.alpha_std_factor * s.alpha_std_paper
    return [
        Claim("alpha_mean", f"the cracks' angle α has mean {s.alpha_mean_paper:g}°",
              f"Fig. 4a, b (experiments): mean α = {s.alpha_mean_paper:g}°",
              f"per-run mean of α, each primary crack's half-opening angle (the mean of its "
              f"two signed face angles; alpha frame): mean ± 2 SE within "
              f"[{s.alpha_mean_paper - s.alpha_mean_tol:g}, "
              f"{s.alpha_mean_paper + s.alpha_mean_tol:g}]°",
              [tolerance_check(g, column_value("alpha_mean_deg"), s.alpha_mean_paper - s.alpha_mean_tol,
                               s.alpha_mean_paper + s.alpha_mean_tol, s, "°")
               for g in groups]),
        Claim("alpha_spread", "α is sharply distributed",
              f"Fig. 4a, b (experiments): standard deviation {s.alpha_std_paper:g}°",
              f"per-run standard deviation of the cracks' α: mean + 2 SE <= {alpha_hi:.3g}° "
              f"({s.alpha_std_factor:g} times the paper's)",
              [tolerance_check(g, column_value("alpha_std_deg"), 0.0, alpha_hi, s, "°")
               for g in groups]),
        Claim("depth_dgamma", "cracks are shallower at larger Δγ",
              "Fig. 4a, b: the larger Δγ gives shallower cracks",
              "mean crack depth (tip − R_T, alpha frame) at the largest Δγ minus that at the "
              "smallest, paired by φ_init: mean + 2 SE over the φ_init values <= 0",
              depth_checks(groups, s)),
    ]


def evaluate(groups: Sequence[Group], s: ReportSettings | None = None) -> list[Claim]:
    """Every claim of :data:`CLAIMS`, checked in every group."""
    s = s or ReportSettings()
    phi_rcp = float(next((r.row.get("surfactant.phi_rcp") for g in groups for r in g.runs
                          if r.row.get("surfactant.phi_rcp")), PHI_RCP))
    claims = [_exponent_claim(q, name, s, groups)
              for q, name in (("R_L", "R_L"), ("R_T", "R_T"), ("W", "W"))]
    return (claims + _band_claims(groups, s, phi_rcp) + _count_claims(groups, s)
            + _alpha_claims(groups, s))


CLAIMS = ("exponent_R_L", "exponent_R_T", "exponent_W", "phi_star", "N_monotone",
          "R_star_monotone", "W_star_flat", "N_strain", "N_mass", "N_mass_star", "no_new_cracks",
          "alpha_mean", "alpha_spread", "depth_dgamma")
