"""The report of ``juggler reproduce``: one run of the paper's protocol beside the paper.

``write_report(results, out_dir)`` takes the typed results of ``Protocol.run`` and writes:

- ``report.md`` (:mod:`.markdown`): the run's world, seed, run time and version, its checks
  marked ✓/✗, and every table of the paper with this run's numbers beside the paper's
  (``juggler.experiments.paper``): bounce variability, the first hit (Figure 2), the second
  hit (section 3.2), hits per run of the three juggling conditions (mean, 95 % confidence
  interval, median, runs capped), the state-based polynomial and the error maps (Figure 5),
  with the figures embedded by relative links;
- the figures (:mod:`.figures`): ``first_hit_errors.png`` (cf. Figure 3),
  ``second_hit_errors.png`` (cf. Figure 4), ``error_maps.png`` (cf. Figure 5) and
  ``hits_per_run.png``;
- ``results.json``: ``results.to_dict()``, and ``hits.csv``: one line per hit
  (:mod:`.files`).

A juggling condition or state model the protocol could not run is reported as not run.
"""

from juggler.experiments.report.files import FILES, write_report

__all__ = ["FILES", "write_report"]
