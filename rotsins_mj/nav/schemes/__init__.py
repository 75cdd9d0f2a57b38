"""The navigation schemes, one module each. Every module in this folder is imported here and
registers its scheme (:func:`rotsins_mj.nav.scheme.register`): a new scheme is a new module.

``SCHEMES`` maps each name to its class, in column order; ``check_names`` refuses an unknown name
in one line.
"""

import importlib
import pkgutil

from ..scheme import check_names, registered

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")

SCHEMES = registered()

__all__ = ["SCHEMES", "check_names"]
