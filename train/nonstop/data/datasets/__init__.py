"""Dataset converters to the canonical motion file: tang2018 (IK from points), aistpp (SMPL .pkl), bvh (CMU, Bandai)."""
