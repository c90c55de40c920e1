"""The static report page of a dataset: ``write_report(DIR)`` writes ``DIR/report/index.html``.

Modules: ``page`` (:func:`~generator.report.page.write_report`, the page), ``sections`` (its
HTML sections), ``images`` (thumbnails, ground-truth maps, scale bars), ``network`` (the
camera-network plot), ``cache`` (``report/cache.json``: images rebuilt only when their sources
change) and ``markup`` (HTML helpers).
"""
