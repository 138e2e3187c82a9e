"""C code for a controller (``cdpm-nlp export``): the generic certified Newton step and
its linear algebra (``core``, ``linalg``), the robot-specific parts (``paper``/``paper_text`` for the
planar point mass, ``pose``/``pose_text`` for the others), and the exported step called from Python
(``ctrack``)."""
