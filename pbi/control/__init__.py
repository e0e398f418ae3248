"""Motor control: task variables and the multi-task controller of the paper's Eq. (8).

``tasks`` (one class per task variable), ``eq8`` (one step in phase space), ``cholesky`` (the
positive-definite solves Eq. 8 and AICO share), ``runner`` (100 Hz against a Robot), ``reach``
(the typical task set). See docs/control.md.
"""
