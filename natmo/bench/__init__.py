"""Benchmarks, the paper-reproduction report and the main job (``natmo demo``).

* :mod:`natmo.bench.suite`: benchmark suites from ``configs/bench/*.yaml``, validated before any run.
* :mod:`natmo.bench.metrics`: motion-quality figures of a Plan (joint travel per limb group,
  integral of tau^T tau, angular momentum about the CoG, distance from the nominal path).
* :mod:`natmo.bench.runner`: seeded runs in parallel, results as CSV, OMPL logs + SQLite, plots
  and a Markdown summary.
* :mod:`natmo.bench.demo`: the main job.
"""
