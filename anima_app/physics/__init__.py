"""Physics on rapier3d: the static world (casts) and the character controller."""
