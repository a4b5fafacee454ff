"""Issue 24's large input: the bunny subdivided twice at level 9, against *Mesh to SDF Grid*."""
