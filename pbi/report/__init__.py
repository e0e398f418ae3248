"""The run report: what a run records for it (:mod:`~pbi.report.record`, the 3-D replay
:mod:`~pbi.report.replay`), its figures (:mod:`~pbi.report.figures`) and the page
(:mod:`~pbi.report.page`)."""
