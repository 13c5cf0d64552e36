"""report.md and report.html of a study: the claims table, the verdict rules, the runs used
and the figures (PNG files beside report.md, inline base64 PNGs in report.html); and
report.json, the claims as data, from which docs/reproduce.md's results table is generated
(:func:`summary_table`, ``make results-table``).

The documents are rendered from one list of claims, so they say the same.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure

from .claims import VERDICTS, Claim

__all__ = ["Report", "FIGURE_DIR", "write_report", "claims_json", "summary_table"]

FIGURE_DIR = "report-figures"
DPI = 150


@dataclass
class Report:
    """What the report says: its title, lines about the study (sweep file, runs, version,
    machine), the claims and the figures as (name, figure, caption)."""

    title: str
    about: list[str]
    claims: list[Claim]
    figures: list[tuple[str, Figure, str]]


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _rows(claims: Sequence[Claim], esc: Callable[[str], str], bold: str
          ) -> list[list[str]]:
    """The table's cells, escaped by ``esc``; a line per group in the measured column
    (joined by <br>, which Markdown tables take too), the verdict wrapped in ``bold``."""
    def measured(c: Claim) -> str:
        return "<br>".join(esc(f"{k.label}: {k.measured} [{k.verdict}"
                               + (f": {k.why}]" if k.why else "]")) for k in c.checks)
    return [[esc(c.claim), esc(c.paper), measured(c), f"{len(c.runs)}",
             bold.format(esc(c.verdict))] for c in claims]


HEADER = ["claim", "paper", "measured here (mean ± standard error over runs)", "runs",
          "verdict"]


def _counts(claims: Sequence[Claim]) -> str:
    v = [c.verdict for c in claims]
    return ", ".join(f"{v.count(x)} {x}" for x in VERDICTS)


def markdown(report: Report, png_names: dict[str, str]) -> str:
    """report.md; ``png_names`` maps a figure to its file, relative to report.md."""
    out = [f"# {report.title}", ""] + [f"- {line}" for line in report.about] + [""]
    out += [f"Verdicts: {_counts(report.claims)}.", "", "## Claims", "",
            "| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    out += ["| " + " | ".join(row) + " |" for row in _rows(report.claims, _cell, "**{}**")]
    out += ["", "## Verdict rules", "",
            "Each claim is checked in every group of runs (one Δγ); its verdict is "
            "'does not hold' when a group fails it, 'holds' when every group holds it, "
            "'cannot tell at this size' when a group measured it but mean ± 2 standard "
            "errors straddle a bound of the rule (or a trend is not significant), otherwise "
            "'not measured at this size' (too few runs). Beside each group's verdict, what "
            "the rule found; a claim of two rules gives each rule's verdict. "
            "SE = std(ddof 1) / sqrt(runs).", ""]
    out += [f"- **{c.claim}**: {c.rule}." for c in report.claims]
    out += ["", "## Runs used", ""]
    for c in report.claims:
        out.append(f"- **{c.claim}** ({len(c.runs)}): "
                   + (", ".join(f"`{r}`" for r in c.runs) or "none"))
    out += ["", "## Figures", ""]
    for name, _, caption in report.figures:
        out += [f"![{name}]({png_names[name]})", "", f"*{caption}*", ""]
    return "\n".join(out)


def html_page(report: Report, pngs: dict[str, bytes]) -> str:
    """report.html, self-contained (figures inline as base64 PNGs)."""
    e = html.escape
    parts = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">",
             f"<title>{e(report.title)}</title>",
             "<style>body{font-family:sans-serif;max-width:75em;margin:auto;padding:1em}"
             "table{border-collapse:collapse}td,th{border:1px solid #999;padding:.3em;"
             "vertical-align:top;font-size:90%}img{max-width:100%}"
             ".holds{background:#d8f0d8}.does-not-hold{background:#f6d6cf}"
             ".cannot-tell-at-this-size{background:#f4ecc8}"
             ".not-measured-at-this-size{background:#eee}</style></head><body>",
             f"<h1>{e(report.title)}</h1>", "<ul>"]
    parts += [f"<li>{e(line)}</li>" for line in report.about]
    parts += ["</ul>", f"<p>Verdicts: {e(_counts(report.claims))}.</p>", "<h2>Claims</h2>",
              "<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in HEADER) + "</tr>"]
    for c, row in zip(report.claims, _rows(report.claims, e, "<b>{}</b>")):
        cls = c.verdict.replace(" ", "-")
        parts.append(f"<tr class=\"{cls}\">" + "".join(f"<td>{x}</td>" for x in row)
                     + "</tr>")
    parts += ["</table>", "<h2>Verdict rules</h2>", "<ul>"]
    parts += [f"<li><b>{e(c.claim)}</b>: {e(c.rule)}.</li>" for c in report.claims]
    parts += ["</ul>", "<h2>Runs used</h2>", "<ul>"]
    parts += [f"<li><b>{e(c.claim)}</b> ({len(c.runs)}): {e(', '.join(c.runs) or 'none')}"
              "</li>" for c in report.claims]
    parts += ["</ul>", "<h2>Figures</h2>"]
    for name, _, caption in report.figures:
        data = base64.b64encode(pngs[name]).decode("ascii")
        parts.append(f"<figure><img alt=\"{e(name)}\" src=\"data:image/png;base64,{data}\">"
                     f"<figcaption>{e(caption)}</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts)


def claims_json(report: Report) -> dict:
    """The report's title, about lines and claims (each with its checks) as plain data."""
    return {"title": report.title, "about": report.about,
            "claims": [{"key": c.key, "claim": c.claim, "paper": c.paper, "rule": c.rule,
                        "verdict": c.verdict, "runs": len(c.runs),
                        "checks": [{"label": k.label, "measured": k.measured,
                                    "verdict": k.verdict, "why": k.why}
                                   for k in c.checks]}
                       for c in report.claims]}


def summary_table(doc: dict) -> str:
    """A short Markdown table of :func:`claims_json`'s claims: the claim, what was measured
    (one line per group of runs) and the verdict."""
    rows = ["| claim | measured | verdict |", "|---|---|---|"]
    for c in doc["claims"]:
        measured = "<br>".join(_cell(f"{k['label']}: {k['measured']}") for k in c["checks"])
        rows.append(f"| {_cell(c['claim'])} | {measured} | {_cell(c['verdict'])} |")
    return "\n".join(rows)


def write_report(report: Report, outdir: str | os.PathLike) -> list[str]:
    """Write DIR/report.md, DIR/report.html, DIR/report.json and DIR/report-figures/NAME.png;
    returns the paths of the three documents."""
    outdir = Path(outdir)
    figdir = outdir / FIGURE_DIR
    figdir.mkdir(parents=True, exist_ok=True)
    pngs = {name: _png(fig) for name, fig, _ in report.figures}
    # A replaced report keeps no figure of an earlier one that this study cannot draw.
    for stale in figdir.glob("*.png"):
        if stale.stem not in pngs:
            stale.unlink()
    names = {}
    for name, data in pngs.items():
        (figdir / f"{name}.png").write_bytes(data)
        names[name] = f"{FIGURE_DIR}/{name}.png"
    md, page = outdir / "report.md", outdir / "report.html"
    md.write_text(markdown(report, names), encoding="utf-8")
    page.write_text(html_page(report, pngs), encoding="utf-8")
    data = outdir / "report.json"
    data.write_text(json.dumps(claims_json(report), indent=1) + "\n", encoding="utf-8")
    return [str(md), str(page), str(data)]
