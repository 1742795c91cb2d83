"""External generalized forces on each axle, unknown to the controllers (Fig. 7)."""
