"""C code for a controller (``cdpm-nlp export``): one pipeline for every robot kind (``build``:
``export_c``, ``build_export``, ``state_of``), the files it writes (``source``: the .c file; ``text``:
the header and README), the generic certified Newton step and its linear algebra (``core``,
``linalg``), the two strategies that supply what differs (``scan`` + ``scan_bake`` for the planar
point mass, ``pose`` for every other kind), and the exported step called from Python (``ctrack``)."""
