"""The built-in measure of the band's mechanics: its stress, from the per-disk virials of a
``run.stress`` file (:mod:`raftan.stress`, docs/mechanics.md; stresses in k/d, lengths in
d). Registered on import, after :mod:`raftan.measures.cracking`: it reads the band edges,
t* and the tracked cracks. It applies only to the files that hold the virials; for the
others the JSON has no ``stress`` block and is what it was without this measure."""

from __future__ import annotations

from typing import Any

from ..stress import STRESS_DR, band_stress, crack_birth_hoop, stress_summary
from .frames import Context
from .outputs import Stress
from .registry import Block, Measure, register
from .results import Results

__all__ = ["STRESS"]


def _stress(ctx: Context) -> None:
    """The band's stress profiles and balance over every frame, and the hoop stress at the
    birth of each crack born after t* (the frame before it is crack-free there)."""
    res, traj = ctx.results, ctx.traj
    edges, jam = res.edges, res.jamming
    band = band_stress(traj, edges.R_T, edges.R_L, STRESS_DR)
    births = [(res.crack_frames[t.born], t.cracks[0].theta) for t in res.tracks if t.born > 0]
    hoop = crack_birth_hoop(traj, edges.R_T, edges.W, births)
    section = stress_summary(band, traj.time, jam.frame_star if jam.jammed else None,
                             traj.param("surfactant", "dgamma"), hoop)
    res.detail["stress"] = Stress(band, section)


def _restore_stress(res: Results) -> Stress | None:
    section: dict[str, Any] | None = res.to_dict().get("stress")
    return None if section is None else Stress(None, section)


STRESS = register(Measure(
    name="stress",
    compute=_stress,
    applies=lambda traj: traj.has_stress,
    blocks=(Block("stress", lambda r: r.stress.section, r"""
- `stress`: for a file with `run.stress` only (absent without), the band's stress
  (`raftan.stress`, [mechanics.md](mechanics.md)), in k/d: `dr` (the annuli, 1 d),
  `balance_margin` and `trailing_ring` (2 d each), `series` (lists over the frames, null
  without a band: `P_peak` and `r_peak`, the largest azimuthal pressure in [R_T - 2 d,
  R_L + 2 d] and its radius; `contact_pressure`, the contacts' alone there; `drag` D, the
  drag per unit length on the disks of that window; `push`, D from its inner end to r_peak;
  `hoop` H; `jump`, sigma_rr(R_L + 2 d) - sigma_rr(R_T - 2 d); `residual` = jump + D + H;
  `sigma_tt_trailing`, the hoop stress of the ring [R_T, R_T + 2 d), tension positive),
  `at_t_star` and `late` (each series at t\* and its mean from t\* on; null without
  jamming), `dgamma`, `ratios` (late push, P_peak and contact_pressure over dgamma) and
  `crack_births` (per crack born after t\*: born_frame, theta_deg, and the hoop stress
  sigma_tt of the trailing ring in the sector theta +- max(W, 2 d)/R_T at the frame before
  its birth and at it, `sigma_tt_sector_before`, `sigma_tt_sector_at_birth`, and the whole
  ring's before, `sigma_tt_ring_before`)""", after="profile"),),
    restore=_restore_stress,
))
