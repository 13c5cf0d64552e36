"""``raftan reproduce``: a study's runs measured against the claims of the source paper
(Bandi, Tallinen & Mahadevan, EPL 2011), as a report with one row per claim and the
paper-style figures (docs/reproduce.md).

- :mod:`raftan.sweep.report_settings`  the ``[reproduce]`` table of a study file
  (:class:`ReportSettings`)
- :mod:`.runs`      a study's point folders read back (analysis.json, run.h5)
- :mod:`.claims`    each claim's measurement and verdict rule
- :mod:`.figures`   the paper-style figures (matplotlib)
- :mod:`.document`  report.md and report.html
"""
