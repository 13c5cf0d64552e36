"""t* v2 on real runs (docs/estimators.md, "Jamming time t* v2"): writes tstar.csv and
peaks.png beside this file.

    git show a31e6c3:pyanalysis/raftan/fronts.py > /tmp/fronts_v1.py     # the first t*
    .venv/bin/python docs/figures/jamming/tstar.py --v1 /tmp/fronts_v1.py RUN.h5 ...

Each run's peak series comes from its trajectory (as raftan analyze finds it) or from the
``series`` of a raftan analyze JSON. Columns: whether the first t* (v1) jams with sat_tol 0.02
(its default) and 0.06, its knee, t_sat, t* v2 with its 68% interval, phi*, the creep, and t* v2 of the same run cut at 0.6 of
its length in ln t past t* (stability under extension).
"""
import argparse
import csv
import importlib.util
import json
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from raftan.analysis import band_edges_at  # noqa: E402
from raftan.fronts import find_jamming, saturation_time  # noqa: E402
from raftan.io import open_trajectory  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def series(path):
    """(name, R_sys, dgamma, phi_init, seed, t, peak, phi_0)."""
    if path.endswith(".json"):
        d = json.load(open(path))
        p = d["parameters"]
        name = (os.path.basename(os.path.dirname(os.path.abspath(path)))
                if os.path.basename(path) == "analysis.json" else os.path.basename(path)[:-5])
        return (name, p["R_sys"], p["dgamma"], p["phi_init"], p["seed"],
                np.array(d["series"]["time"], float),
                np.array(d["series"]["phi_peak"], float), d["phi_0"])
    with open_trajectory(path) as tr:
        e = band_edges_at(tr, list(range(tr.n_frames)))
        return (os.path.basename(path)[:-3], tr.system_radius, tr.param("surfactant", "dgamma"),
                tr.phi_init, tr.parameters.get("seed"), np.asarray(tr.time, float), e.peak,
                tr.phi_init)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--v1", help="a copy of the first t*'s fronts.py")
    ap.add_argument("--plot", nargs="*", default=None, help="names to draw (default: all)")
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args()
    v1 = None
    if a.v1:
        spec = importlib.util.spec_from_file_location("fronts_v1", a.v1)
        v1 = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = v1                 # its dataclasses look their module up
        spec.loader.exec_module(v1)
    rows, drawn = [], []
    for path in a.runs:
        name, R, dg, phi_init, seed, t, y, phi_0 = series(path)
        j = find_jamming(t, y, phi_0)
        s = saturation_time(t, y, phi_0)
        row = {"run": name, "R_sys": R, "dgamma": dg, "phi_init": phi_init, "seed": seed,
               "frames": t.size, "t_end": round(float(t[-1]), 2),
               "t_sat": round(s.t_sat, 2) if s else None}
        o = None
        if v1:
            o = v1.find_jamming(t, y, phi_0)
            row["v1_jammed"] = o.jammed
            row["v1_jammed_sat_tol_0.06"] = v1.find_jamming(t, y, phi_0, tol=0.06).jammed
            row["v1_t_knee"] = round(o.t_knee, 2) if o.t_knee else None
        row.update({"jammed": j.jammed, "t_star": j.t_star and round(j.t_star, 2),
                    "t_star_lo": j.t_star_lo and round(j.t_star_lo, 2),
                    "t_star_hi": j.t_star_hi and round(j.t_star_hi, 2),
                    "phi_star": j.phi_star and round(j.phi_star, 4),
                    "creep": j.creep and round(j.creep, 4),
                    "creep_ratio": j.creep_ratio and round(j.creep_ratio, 3),
                    "t_end_cut": None, "t_star_cut": None})
        if j.jammed:
            x = np.log(t)
            n = int(np.searchsorted(x, np.log(j.t_star) + 0.6 * (x[-1] - np.log(j.t_star))))
            c = find_jamming(t[:n], y[:n], phi_0)
            row["t_end_cut"] = round(float(t[n - 1]), 2)
            row["t_star_cut"] = round(c.t_star, 2) if c.jammed else None
        rows.append(row)
        if a.plot is None or name in a.plot:
            drawn.append((name, R, dg, phi_init, seed, t, y, j, o))
    with open(os.path.join(HERE, "tstar.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    cols = 4
    nrow = (len(drawn) + cols - 1) // cols
    fig, axs = plt.subplots(nrow, cols, figsize=(14, 2.6 * nrow), squeeze=False)
    for ax, (name, R, dg, phi_init, seed, t, y, j, o) in zip(axs.flat, drawn):
        ax.semilogx(t, y, ".-", ms=2.5, lw=0.5, color="k")
        if j.t_star_lo:
            ax.axvspan(j.t_star_lo, j.t_star_hi, color="C0", alpha=0.2)
        if j.t_knee:
            ax.axvline(j.t_knee, color="C0", ls="-" if j.jammed else ":",
                       label=f"v2 {j.t_knee:.3g}" + ("" if j.jammed else " not jammed"))
        if o is not None and o.t_knee:
            ax.axvline(o.t_knee, color="C3", ls="--",
                       label=f"v1 {o.t_knee:.3g}" + ("" if o.jammed else " not jammed"))
        ax.set_title(f"{name if '=' not in name else 'phi_init ' + str(phi_init)}: "
                     f"R {R:g} d, dgamma {dg:g}, seed {seed}", fontsize=8)
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in axs.flat[len(drawn):]:
        ax.axis("off")
    fig.supxlabel("t (tau)")
    fig.supylabel("peak phi_p")
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "peaks.png"), dpi=80)


if __name__ == "__main__":
    main()
