"""What ignoring sag costs: where the lengths of a straight-cable model really put the
end-effector (``paper`` for the planar point mass, ``pose`` for the others)."""
