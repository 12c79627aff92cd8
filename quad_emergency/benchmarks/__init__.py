"""Benchmarks behind ``make bench`` / ``quad-emergency bench``.

Each suite is a module here with ``TITLE`` and ``run(quick) -> str`` returning a Markdown
section (tables of medians and the goal each figure is held to). :func:`run_suites` writes
every suite's section to ``docs/bench/<suite>.md`` with the machine it ran on and assembles
``docs/benchmarks.md`` from all saved sections, so one suite can be re-run alone. A suite with
``EMBED = 'name.md'`` also replaces its block in ``docs/name.md`` (between
``<!-- bench:<suite> begin -->`` and ``<!-- bench:<suite> end -->``).
"""

SUITES = ('trim', 'landing', 'planning', 'sim', 'fastloop', 'detection', 'mission', 'graph',
          'robust')
