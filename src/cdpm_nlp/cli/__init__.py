"""The command line ``cdpm-nlp`` (``main``): argument parsing (``args``), shared pieces
(``common``), the path commands (``path``, ``pose_path``) and the spatial and rigid-platform commands
(``pose``)."""
