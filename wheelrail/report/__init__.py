"""``wheelrail report``: the paper reproduction (figures, claims, parameter study) and its
independent finite-beam reference."""
