"""The command line ``cdpm-nlp`` (``main``): argument parsing (``args``), one module per command for
every robot kind (``dk``: validate and dk; ``ik``; ``workspace``: workspace and run; ``path``;
``export``), what one solution prints and writes (``text``), poses read from CSV files (``poses``) and
shared pieces (``common``)."""
