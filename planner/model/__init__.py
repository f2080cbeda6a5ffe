"""The model layer: the partitioned system (``system``), built from a URDF (``urdf``), its
equation of motion as CasADi functions (``symbolic``) and numerically (``numeric``)."""
