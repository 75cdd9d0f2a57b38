"""Code that exists to verify: the closure of the ideal chain, the linear model against the physics,
analytic increment streams, and the shock absorber's modes."""
