"""Reports written by the commands: the paper's case study tables and figures
(``reproduce``, ``paper``), the spatial and rigid-platform reports (``pose``), and the path reports
(``path``, for every kind), behind one interface for the commands (``any_kind``). Figures come
from ``cdpm_nlp.plots``."""
