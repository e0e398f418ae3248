"""Motor control: task variables and the multi-task controller of the paper's Eq. (8).

``tasks`` (one class per task variable), ``eq8`` (one step in phase space), ``runner``
(100 Hz against a Robot), ``reach`` (the typical task set), ``prior`` (the internal model
from a scene file's nominal poses). See docs/control.md.
"""
