"""Navigation: the strapdown core and, built on it, the computation schemes."""
