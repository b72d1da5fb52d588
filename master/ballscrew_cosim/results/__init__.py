"""Results for people and for CI: compare two runs (numbers within tolerances, time series in a
tolerance tube), regression suites with JUnit output, and a self-contained ``report.html``.

One job per module: :mod:`.tube` (the csv-compare / funnel tube), :mod:`.tolerances` (the rules,
defaults in ``tolerances.yaml``), :mod:`.inputs` (reading a results folder, summary.json or CSV),
:mod:`.compare` (the verdict per quantity), :mod:`.formats` (text table, JSON), :mod:`.junit`,
:mod:`.html` (self-contained pages, inline figures, the compare page), :mod:`.report` and
:mod:`.report_words` (``report.html``), :mod:`.suite` and :mod:`.regress` (suites),
:mod:`.cli` (the ``compare``, ``regress`` and ``report`` commands).
"""
