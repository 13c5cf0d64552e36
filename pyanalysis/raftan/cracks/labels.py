"""The labelled set of real cracks: frames of real runs, crops to label by eye, and the
detectors' precision, recall and alpha error against the labels (docs/crack-labels.md).

A labelled *frame* is the band of one frame of a real run: the disks within R_T - 6 d and
R_L + 3 d of the centre (positions and diameters, d) with the run's R_T and R_L there,
stored as ``FRAME.npz`` under the set's folder. A *label* (one row of ``labels.csv``) is
one opening of that band seen on an enlarged crop about the radial line at ``crop_deg``:
its ``kind`` (``primary``: an opening from the hole whose mouth lies at the trailing edge;
``branch``: a notch whose mouth lies on another crack's wall; ``none``: not a crack, e.g.
a dent of the trailing edge), and for a primary crack the tip and two points on each face
read off the crop's grid by hand, in the crop's coordinates (u, v) in d: v along the radial
line at ``crop_deg`` from the centre, u across it, positive towards smaller theta (to the
right on the crop). The opening's angle is that of its hand-marked tip (the crop's angle
when no tip is marked).

Matching: a detected crack matches the nearest labelled opening whose tip lies within the
detected crack's angular span, widened by ``match_arc`` (default 2 d) of arc at R_T (a labelled
primary crack whose tip lies within the unwidened span first); a labelled primary crack matched by a detected
primary crack is a true positive, a detected primary matched to no labelled primary a
false positive (precision = TP / detected), a labelled primary left unmatched a miss
(recall = TP / labelled). The alpha error of a match is the detected half-opening angle
minus the one measured by hand (the mean of the two hand-drawn faces' signed angles to the
radial line through the hand-marked tip, sign as in :mod:`raftan.cracks.detector`).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

__all__ = ["LabelFrame", "Label", "save_frame", "load_frame", "read_labels", "hand_faces",
           "Evaluation", "evaluate", "primaries_of", "draw_crop", "draw_strips", "main"]

FACE_COLUMNS = ("tip_u", "tip_v", "cw_u1", "cw_v1", "cw_u2", "cw_v2",
                "ccw_u1", "ccw_v1", "ccw_u2", "ccw_v2")


@dataclass
class LabelFrame:
    """One labelled band: ``name`` (file stem), disks (``positions`` (n, 2), ``diameters``
    (n,), d), the band edges ``R_T``, ``R_L`` (d), and where it comes from (``source``:
    run, frame, time)."""

    name: str
    positions: np.ndarray
    diameters: np.ndarray
    R_T: float
    R_L: float
    source: str


def save_frame(folder: str, name: str, positions: np.ndarray, diameters: np.ndarray,
               R_T: float, R_L: float, source: str) -> str:
    """Store the band of a frame (the disks within R_T - 6 d and R_L + 3 d), float32."""
    r = np.hypot(positions[:, 0], positions[:, 1])
    keep = (r > R_T - 6.0) & (r < R_L + 3.0)
    path = os.path.join(folder, name + ".npz")
    np.savez_compressed(path, positions=positions[keep].astype(np.float32),
                        diameters=diameters[keep].astype(np.float32), R_T=R_T, R_L=R_L,
                        source=source)
    return path


def load_frame(folder: str, name: str) -> LabelFrame:
    with np.load(os.path.join(folder, name + ".npz")) as z:
        return LabelFrame(name, z["positions"].astype(float), z["diameters"].astype(float),
                          float(z["R_T"]), float(z["R_L"]), str(z["source"]))


@dataclass
class Label:
    """One labelled opening (module docstring); face fields NaN when not measured."""

    frame: str
    crop_deg: float
    kind: str
    faces: dict[str, float]
    note: str = ""

    @property
    def theta_deg(self) -> float:
        """The tip's angle, degrees: the crop's, moved by the hand-marked tip when given."""
        u, v = self.faces["tip_u"], self.faces["tip_v"]
        if np.isfinite(u) and np.isfinite(v):
            return float((self.crop_deg - np.degrees(np.arctan2(u, v))) % 360.0)
        return self.crop_deg

    @property
    def alpha(self) -> float | None:
        """The hand-measured half-opening angle, degrees (None without faces)."""
        f = hand_faces(self)
        return None if f is None else 0.5 * (f[0] + f[1])


def read_labels(path: str) -> list[Label]:
    out = []
    with open(path, newline="") as fh:
        for row in csv.DictReader(line for line in fh if not line.startswith("#")):
            faces = {k: float(row[k]) if row.get(k, "").strip() else float("nan")
                     for k in FACE_COLUMNS}
            if row["kind"] not in ("primary", "branch", "none"):
                raise ValueError(f"{path}: unknown kind {row['kind']!r}")
            out.append(Label(row["frame"], float(row["crop_deg"]), row["kind"], faces,
                             row.get("note", "")))
    return out


def hand_faces(label: Label) -> tuple[float, float] | None:
    """(cw, ccw) signed face angles of a hand-labelled crack, degrees, or None.

    Crop coordinates: v outwards along the radial line at theta_deg, u towards smaller
    theta. The radial line through the tip points from the centre (u, v) = (0, 0) to the
    tip; each face is the line through its two points, directed inwards."""
    f = label.faces
    if not all(np.isfinite(f[k]) for k in FACE_COLUMNS):
        return None
    tip = np.array([f["tip_u"], f["tip_v"]])
    e_r = tip / np.linalg.norm(tip)
    inward = -e_r
    towards_cw = np.array([e_r[1], -e_r[0]])           # u grows towards cw (smaller theta)
    out = []
    for side, sgn in (("cw", 1.0), ("ccw", -1.0)):
        p1 = np.array([f[f"{side}_u1"], f[f"{side}_v1"]])
        p2 = np.array([f[f"{side}_u2"], f[f"{side}_v2"]])
        d = p2 - p1
        if d @ inward < 0:
            d = -d
        out.append(float(np.degrees(np.arctan2(sgn * (d @ towards_cw), d @ inward))))
    return out[0], out[1]


@dataclass
class Evaluation:
    """A detector against the labels (module docstring)."""

    labelled: int            # labelled primary cracks
    detected: int            # detected primary cracks
    true_pos: int
    alpha_err: np.ndarray    # detected - hand half-opening angle of matched cracks, degrees
    false_pos: list[tuple[str, float]]   # (frame, theta_deg) of unmatched detections
    missed: list[tuple[str, float]]      # labelled primary cracks not found
    as_branch_or_none: list[tuple[str, float, str]]   # detections matched to non-primaries

    @property
    def precision(self) -> float:
        return self.true_pos / self.detected if self.detected else float("nan")

    @property
    def recall(self) -> float:
        return self.true_pos / self.labelled if self.labelled else float("nan")

    def as_dict(self) -> dict:
        e = self.alpha_err
        return {"labelled_primary": self.labelled, "detected_primary": self.detected,
                "true_positives": self.true_pos, "precision": self.precision,
                "recall": self.recall, "alpha_measured": int(e.size),
                "alpha_bias_deg": float(e.mean()) if e.size else None,
                "alpha_rms_error_deg": float(np.sqrt((e ** 2).mean())) if e.size else None,
                "false_positives": [list(x) for x in self.false_pos],
                "missed": [list(x) for x in self.missed],
                "matched_to_branch_or_none": [list(x) for x in self.as_branch_or_none]}


Detection = Callable[[LabelFrame], list[tuple[float, float | None, tuple[float, float]]]]


def evaluate(detect: Detection, frames: Sequence[LabelFrame], labels: Sequence[Label],
             match_arc: float = 2.0) -> Evaluation:
    """Score ``detect`` against the labels of ``frames``.

    ``detect`` maps a frame to its primary cracks as (tip theta_deg, half-opening alpha in
    degrees or None, angular span (from, to) in degrees). A detection and a labelled
    opening match when the label's tip lies within the detection's span widened by
    ``match_arc`` d of arc at R_T on each side; each is matched at most once, nearest tips
    first, except that a labelled primary crack whose tip lies within the detection's own
    (unwidened) span is matched before any other label: the detection is that opening,
    whatever its tip (a primary crack whose apex is a slot narrower than a disk, with a
    labelled corner on the opening's roof below it, is found as the opening)."""
    labelled = detected = tp = 0
    errs: list[float] = []
    fps: list[tuple[str, float]] = []
    missed: list[tuple[str, float]] = []
    other: list[tuple[str, float, str]] = []
    for fr in frames:
        mine = [lb for lb in labels if lb.frame == fr.name]
        found = detect(fr)
        detected += len(found)
        labelled += sum(lb.kind == "primary" for lb in mine)
        widen = np.degrees(match_arc / fr.R_T)
        pairs = []
        for di, (th, _, (lo, hi)) in enumerate(found):
            mid = 0.5 * (lo + hi)
            for li, lb in enumerate(mine):
                rel = (lb.theta_deg - mid + 180.0) % 360.0 - 180.0
                if mid + rel >= lo - widen and mid + rel <= hi + widen:
                    inside = lb.kind == "primary" and lo <= mid + rel <= hi
                    pairs.append((not inside,
                                  abs((lb.theta_deg - th + 180.0) % 360.0 - 180.0), di, li))
        used_d: set[int] = set()
        taken: set[int] = set()
        for _, _, di, li in sorted(pairs):
            if di in used_d or li in taken:
                continue
            used_d.add(di)
            taken.add(li)
            lb = mine[li]
            if lb.kind == "primary":
                tp += 1
                a_det, a_hand = found[di][1], lb.alpha
                if a_det is not None and a_hand is not None:
                    errs.append(a_det - a_hand)
            else:
                other.append((fr.name, found[di][0], lb.kind))
        fps += [(fr.name, found[di][0]) for di in range(len(found)) if di not in used_d]
        missed += [(fr.name, lb.theta_deg) for li, lb in enumerate(mine)
                   if lb.kind == "primary" and li not in taken]
    false_pos = fps + [(f, t) for f, t, _ in other]
    return Evaluation(labelled, detected, tp, np.array(errs), false_pos, missed, other)


# ------------------------------------------------------------------ crops to label by eye
def _rotated(fr: LabelFrame, theta_deg: float) -> np.ndarray:
    """Disk centres in crop coordinates (u, v) about the radial line at theta_deg."""
    t = np.radians(theta_deg)
    e_r = np.array([np.cos(t), np.sin(t)])
    e_cw = np.array([np.sin(t), -np.cos(t)])
    return np.column_stack([fr.positions @ e_cw, fr.positions @ e_r])


def draw_crop(fr: LabelFrame, theta_deg: float, path: str, half_width: float | None = None,
              marks: Sequence[tuple[float, str, str]] = (), scale: float = 0.22) -> None:
    """An enlarged crop of the band about the radial line at ``theta_deg``: disks to
    scale, a 1 d grid (labels every 5 d) in crop coordinates (u, v), R_T and R_L as arcs;
    ``marks`` (theta_deg, text, colour) are drawn as ticks above the band's leading edge,
    so nothing is drawn over the disks; ``scale`` in inches per d."""
    from matplotlib.collections import EllipseCollection
    from matplotlib.figure import Figure

    W = fr.R_L - fr.R_T
    h = half_width or max(8.0, 0.7 * W)
    v0, v1 = fr.R_T - 5.0, fr.R_L + 2.0
    uv = _rotated(fr, theta_deg)
    m = (np.abs(uv[:, 0]) < h + 1) & (uv[:, 1] > v0 - 1) & (uv[:, 1] < v1 + 1)
    fig = Figure(figsize=(2 * h * scale + 0.8, (v1 - v0) * scale + 0.6), dpi=100)
    ax = fig.add_axes([0.6 / (2 * h * scale + 0.8), 0.4 / ((v1 - v0) * scale + 0.6),
                       2 * h * scale / (2 * h * scale + 0.8),
                       (v1 - v0) * scale / ((v1 - v0) * scale + 0.6)])
    ax.add_collection(EllipseCollection(fr.diameters[m], fr.diameters[m], 0, units="xy",
                                        offsets=uv[m], offset_transform=ax.transData,
                                        facecolors="0.15", edgecolors="none"))
    for g in np.arange(np.ceil(-h), h + 1e-9):
        ax.axvline(g, color="tab:cyan" if g % 5 == 0 else "0.8", lw=0.6 if g % 5 == 0 else 0.3,
                   zorder=0)
    for g in np.arange(np.ceil(v0), v1 + 1e-9):
        ax.axhline(g, color="tab:cyan" if g % 5 == 0 else "0.8", lw=0.6 if g % 5 == 0 else 0.3,
                   zorder=0)
    s = np.linspace(-h, h, 200)
    for R, c in ((fr.R_T, "tab:blue"), (fr.R_L, "tab:green")):
        ax.plot(s, np.sqrt(np.maximum(R ** 2 - s ** 2, 0)), color=c, lw=0.6, ls="--")
    for th, text, colour in marks:
        u = np.radians(((theta_deg - th + 180) % 360) - 180) * fr.R_L
        if abs(u) < h:
            ax.annotate(text, (u, v1 - 0.2), ha="center", va="top", fontsize=7, color=colour,
                        arrowprops=None)
    ax.set_xlim(-h, h)
    ax.set_ylim(v0, v1)
    ax.set_aspect("equal")
    ax.set_xticks(np.arange(np.ceil(-h / 5) * 5, h + 1e-9, 5))
    ax.set_yticks(np.arange(np.ceil(v0 / 5) * 5, v1 + 1e-9, 5))
    ax.tick_params(labelsize=7)
    ax.set_title(f"{fr.name} theta {theta_deg:.1f} deg  (u towards smaller theta ->)",
                 fontsize=7)
    fig.savefig(path)


def draw_strips(fr: LabelFrame, stem: str, segment_deg: float = 30.0) -> list[str]:
    """The band unwrapped (arc length at R_T across, r up), in segments of ``segment_deg``,
    theta marked every degree (labels every 5): the overview to find every opening on."""
    from matplotlib.collections import EllipseCollection
    from matplotlib.figure import Figure

    r = np.hypot(fr.positions[:, 0], fr.positions[:, 1])
    th = np.degrees(np.arctan2(fr.positions[:, 1], fr.positions[:, 0])) % 360.0
    paths = []
    for a0 in np.arange(0.0, 360.0, segment_deg):
        a1 = a0 + segment_deg
        m = (th >= a0 - 1) & (th < a1 + 1)
        x = np.radians(th[m]) * fr.R_T
        width = np.radians(segment_deg) * fr.R_T
        height = fr.R_L - fr.R_T + 8
        fig = Figure(figsize=(width * 0.12 + 0.5, height * 0.12 + 0.5), dpi=100)
        ax = fig.add_axes([0.04, 0.12, 0.94, 0.82])
        ax.add_collection(EllipseCollection(fr.diameters[m], fr.diameters[m], 0, units="xy",
                                            offsets=np.column_stack([x, r[m]]),
                                            offset_transform=ax.transData, facecolors="0.15"))
        ax.axhline(fr.R_T, color="tab:blue", lw=0.5)
        ax.axhline(fr.R_L, color="tab:green", lw=0.5)
        ticks = np.arange(np.ceil(a0), a1 + 1e-9, 1.0)
        ax.set_xticks(np.radians(ticks) * fr.R_T)
        ax.set_xticklabels([f"{t:.0f}" if t % 5 == 0 else "" for t in ticks], fontsize=7)
        ax.set_xlim(np.radians(a1) * fr.R_T, np.radians(a0) * fr.R_T)   # theta grows left
        ax.set_ylim(fr.R_T - 5, fr.R_L + 3)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        p = f"{stem}_{int(a0):03d}.png"
        fig.savefig(p)
        paths.append(p)
    return paths


def primaries_of(detector) -> Detection:
    """The :data:`Detection` of a :class:`raftan.cracks.detector.CrackDetector`."""
    def detect(fr: LabelFrame) -> list[tuple[float, float | None, tuple[float, float]]]:
        res = detector.compute(fr.positions, fr.diameters, fr.R_T, fr.R_L)
        return [(c.theta, c.alpha, tuple(np.degrees(c.span))) for c in res.cracks]
    return detect


def main(argv: list[str]) -> int:
    """``python -m raftan.cracks.labels evaluate FOLDER`` scores the default detector on
    the labelled set in FOLDER (labels.csv, frames/) and prints its JSON;
    ``python -m raftan.cracks.labels crops FOLDER FRAME DEG... -o OUT`` draws crops to
    label."""
    import json
    import sys

    from .detector import CrackDetector

    if len(argv) >= 2 and argv[0] == "evaluate":
        folder = argv[1]
        labels = read_labels(os.path.join(folder, "labels.csv"))
        frames = [load_frame(os.path.join(folder, "frames"), n)
                  for n in sorted({lb.frame for lb in labels})]
        doc = {"total": evaluate(primaries_of(CrackDetector()), frames, labels).as_dict(),
               "frames": {fr.name: {"source": fr.source, **evaluate(
                   primaries_of(CrackDetector()), [fr], labels).as_dict()} for fr in frames}}
        json.dump(doc, sys.stdout, indent=1)
        print()
        return 0
    if len(argv) >= 5 and argv[0] == "crops" and "-o" in argv:
        k = argv.index("-o")
        out, (folder, name), degs = argv[k + 1], argv[1:3], argv[3:k]
        fr = load_frame(os.path.join(folder, "frames"), name)
        os.makedirs(out, exist_ok=True)
        for d in degs:
            draw_crop(fr, float(d), os.path.join(out, f"{name}_{float(d):05.1f}.png"),
                      half_width=11.0)
        return 0
    print(main.__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    import sys

    sys.exit(main(sys.argv[1:]))
