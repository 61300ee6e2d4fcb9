"""Building blocks shared by the algorithms: layers, the critic ensemble, losses, the training base."""
