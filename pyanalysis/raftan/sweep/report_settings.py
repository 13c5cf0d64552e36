"""The ``[reproduce]`` table of a study file: which runs the figures show, which crack
count series the claims use, and the tolerances of the verdict rules (docs/reproduce.md).
Read with the rest of the sweep file (:mod:`raftan.sweep.file`), used by
:mod:`raftan.reproduce`."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ReportSettings"]


@dataclass(frozen=True)
class ReportSettings:
    """Report settings (angles in degrees, lengths in d); every field may be given in a
    study file's ``[reproduce]`` table."""

    # Key of analysis.json's "cracks" block holding N at each of cracks.times (from t* on):
    # N(t), the primary cracks tracked forwards in time (a crack exists once it persists
    # for three frames); "N_detected_series" is the count of each frame on its own.
    n_series: str = "N_series"
    phi_init_shown: float = 0.3       # runs nearest this phi_init appear in per-run figures
    min_fit_decades: float = 0.5      # an exponent counts when its fit spans this in log10 t
    exponent_tol: float = 0.05        # |exponent - 3/4| allowed
    phi_star_tol: float = 0.03        # |phi* - phi_RCP| allowed ("close to phi_RCP")
    w_star_change: float = 0.25       # relative change of W* across the phi_init range
    n_strain_factor: float = 1.5      # N / (2 pi R*/W*) within [1/f, f]
    n_mass_slope_tol: float = 0.25    # |d ln N / d ln phi_init + 1| allowed
    c2_factor: float = 3.0            # C2 within [1/f, f] ("of order one")
    new_crack_fraction: float = 0.2   # largest share of the final cracks born after t*
    alpha_mean_paper: float = 34.0    # the paper's mean alpha (experiments)
    alpha_std_paper: float = 6.97     # the paper's standard deviation of alpha
    alpha_mean_tol: float = 5.0       # |mean alpha - paper| allowed
    alpha_std_factor: float = 1.5     # spread at most this times the paper's
    min_runs: int = 2                 # runs needed for a mean with a standard error
    p_value: float = 0.05             # significance of a monotone trend (Spearman)
