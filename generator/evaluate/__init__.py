"""Score a reconstruction against a dataset's exact ground truth (``plasterbench evaluate``; no renderer).

Start at :mod:`generator.evaluate.core` (``evaluate`` and the table of reconstruction kinds);
the inputs are :class:`~generator.evaluate.settings.Reconstruction` and
:class:`~generator.evaluate.settings.Settings`, the result an
:class:`~generator.evaluate.results.Evaluation` that :func:`~generator.evaluate.results.write_evaluation`
writes. docs/metrics.md gives every formula.
"""
