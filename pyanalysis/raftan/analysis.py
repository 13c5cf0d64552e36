"""The full analysis of one trajectory: profiles, band edges, jamming, scaling, cracks, theory.

``Analysis(settings).compute(trajectory)`` runs the registered measures
(:mod:`raftan.measures`) in order and returns a :class:`Results`, whose ``to_dict()`` is the
JSON document of ``raftan analyze --json`` (keys listed in docs/analysis.md).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import TrajectoryError
from .io import Trajectory, open_trajectory
from .jsonfile import read_json
from .measures import Results, Settings, measures, settings_of
from .measures.frames import (Context, band_edges_at, crack_detector, cracks_at,
                              stride_frames, wall_contact, window_frames)
from .measures.outputs import CrackWindow

__all__ = ["Settings", "settings_of", "Results", "Analysis", "save_profiles", "stride_frames",
           "cracks_at", "band_edges_at", "CrackWindow", "window_frames", "profiles_path",
           "wall_contact", "crack_detector", "results_of", "is_analysis_json"]


class Analysis:
    """Analyse a trajectory with fixed :class:`Settings`; see :meth:`compute`."""

    def __init__(self, settings: Settings | None = None) -> None:
        self.settings = settings or Settings()

    def compute(self, traj: Trajectory) -> Results:
        """Run every registered measure, in order, on the complete frames of ``traj``: those
        that apply to it (:attr:`~raftan.measures.registry.Measure.applies`; the others are
        named in ``Results.not_applied``)."""
        res = self._start(traj)
        res.not_applied = tuple(m.name for m in measures()
                                if m.applies is not None and not m.applies(traj))
        ctx = Context(traj, self.settings, res)
        for m in measures():
            if m.compute is not None and m.name not in res.not_applied:
                m.compute(ctx)
        return res

    def complete(self, res: Results, traj: Trajectory, names: tuple[str, ...]) -> None:
        """Run the measures ``names`` on ``traj`` into ``res``, a stored analysis of it:
        what its JSON does not keep (the profile of every frame) for the figures."""
        ctx = Context(traj, self.settings, res)
        for m in measures():
            if m.name in names and m.compute is not None and m.name not in res.not_applied:
                m.compute(ctx)

    def _start(self, traj: Trajectory) -> Results:
        """The Results of ``traj`` before any measure: what the file holds."""
        F = traj.n_frames
        if F == 0:
            raise TrajectoryError(f"{traj.path}: no complete frame to analyse")
        warnings = [w for w in (traj.incomplete_warning,) if w]
        if traj.frames_skipped:
            warnings.append(f"{traj.path}: analysed {F} complete frames, skipped "
                            f"{traj.frames_skipped} incomplete")
        return Results(
            path=traj.path, settings=self.settings, n_particles=traj.n_particles,
            frames_stored=traj.frames_stored, frames_skipped=traj.frames_skipped,
            time=traj.time, step=traj.step, front_radius=traj.observables.get("front_radius"),
            parameters=_parameters(traj), units=traj.units.as_dict(), phi_rcp=traj.phi_rcp,
            phi_init=traj.phi_init, messages=[], warnings=warnings, run=traj.run_status)


def _parameters(traj: Trajectory) -> dict[str, Any]:
    """The run parameters the JSON reports."""
    return {
        "engine": traj.parameters.get("engine", traj.param("run", "engine")),
        "seed": traj.parameters.get("seed"),
        "raftbox_version": traj.parameters.get("raftbox_version"),
        "raftbox_build": traj.parameters.get("raftbox_build"),
        "raftbox_build_kind": traj.parameters.get("raftbox_build_kind"),
        "R_sys": traj.system_radius,
        "phi_init": traj.phi_init,
        "phi_rcp": traj.phi_rcp,
        "dgamma": traj.param("surfactant", "dgamma"),
        "K": traj.param("surfactant", "K"),
        "t_start": traj.parameters.get("t_start"),
        "dt": traj.parameters.get("dt", traj.param("run", "dt")),
    }


def is_analysis_json(path: str) -> bool:
    """Whether ``path`` names an analysis JSON (``raftan analyze --json``) by its name."""
    return path.lower().endswith(".json")


def _stored(path: str) -> Results:
    doc = read_json(path)
    if doc is None or "series" not in doc:
        raise TrajectoryError(f"{path}: not an analysis JSON (raftan analyze --json)")
    return Results.from_json(doc)


def results_of(paths: Sequence[str], settings: Settings) -> list[Results]:
    """The Results of each of ``paths``: an analysis JSON (:func:`is_analysis_json`) read
    back, with the settings it was made with; else the trajectory analysed with
    ``settings``. Every input is opened (and so checked) before any is analysed, so that
    bad input is reported at once, not after the analyses of those before it;
    TrajectoryError for one that is neither."""
    with contextlib.ExitStack() as stack:
        inputs = [_stored(p) if is_analysis_json(p) else stack.enter_context(open_trajectory(p))
                  for p in paths]
        return [x if isinstance(x, Results) else Analysis(settings).compute(x) for x in inputs]


def profiles_path(path: str) -> str:
    """The file :func:`save_profiles` writes for ``path``: ``path`` itself for .npz, .h5 and
    .hdf5, else ``path`` + ".npz"."""
    return path if path.lower().endswith((".npz", ".h5", ".hdf5")) else path + ".npz"


def save_profiles(results: Results, path: str) -> None:
    """Write phi_theta(r, t) and the band-edge series to ``path``: an ``.npz`` file, or HDF5
    for ``.h5``/``.hdf5``. Arrays: r (K,) d, r_edges (K+1,) d, time (F,) tau, phi (F, K),
    R_T, R_L, W, phi_peak (F,); with run.stress also stress_r (K',) d and sigma_rr, sigma_tt,
    pressure (F, K') in k/d (raftan.stress)."""
    dr = results.settings.dr
    arrays = {
        "r": results.r,
        "r_edges": np.arange(results.r.size + 1) * dr,
        "time": results.time,
        "step": results.step,
        "phi": results.phi,
        "R_T": results.edges.R_T,
        "R_L": results.edges.R_L,
        "W": results.edges.W,
        "phi_peak": results.edges.peak,
    }
    stress = results.stress
    if stress is not None and stress.band is not None:   # run.stress: on their own grid, k/d
        bs = stress.band
        arrays.update({"stress_r": bs.r, "sigma_rr": bs.sigma_rr, "sigma_tt": bs.sigma_tt,
                       "pressure": bs.pressure})
    path = profiles_path(path)
    if path.lower().endswith((".h5", ".hdf5")):
        import h5py

        with h5py.File(path, "w") as f:
            for k, v in arrays.items():
                f.create_dataset(k, data=v, compression="gzip" if v.ndim > 1 else None)
            f.attrs["source"] = results.path
            f.attrs["dr"] = dr
    else:
        np.savez_compressed(path, **arrays)
    results.saved_to = path
