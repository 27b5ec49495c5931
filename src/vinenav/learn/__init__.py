"""Learning from the field: the depth layer labels RGB frames for the CNN backup."""
