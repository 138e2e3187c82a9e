"""Reports written by the commands: the paper's case study tables and figures
(``reproduce``, ``paper``), the spatial and rigid-platform reports (``pose``), and the path reports
(``path``, ``pose_path``). Figures come from ``cdpm_nlp.plots``."""
