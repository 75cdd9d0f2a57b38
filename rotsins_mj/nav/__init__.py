"""Navigation: the strapdown mechanization, the schemes (one module each in ``schemes/``, registered
by :func:`rotsins_mj.nav.scheme.register`), their initialisers, and the stage that runs them side
by side."""
