"""Results for people and for CI: compare two runs (scalars with tolerances, time series in a
tolerance tube), regression suites with JUnit output, and a self-contained ``report.html``.

Modules: :mod:`.tube` (the tube algorithm), :mod:`.tolerances` (the rules and their file),
:mod:`.inputs` (reading a results folder or file), :mod:`.compare` (the verdict per quantity),
:mod:`.junit`, :mod:`.html` (pages and inline figures), :mod:`.report` (``report.html``),
:mod:`.regress` (suites), :mod:`.cli` (the ``compare``, ``regress`` and ``report`` commands).
"""
