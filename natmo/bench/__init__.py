"""Benchmarks, the paper-reproduction report and the main job (``natmo demo``).

* :mod:`natmo.bench.suite`: benchmark suites from ``configs/bench/*.yaml``, validated before any run.
* :mod:`natmo.bench.metrics`: a run's columns: the measures of :mod:`natmo.world.measures` as
  planned and as executed in MuJoCo (``<measure>_executed``), and the distance from the nominal path.
* :mod:`natmo.bench.runner`: seeded runs in parallel, results as CSV, OMPL logs + SQLite, plots
  and a Markdown summary.
* :mod:`natmo.bench.demo`: the main job.
"""
