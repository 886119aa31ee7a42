"""vsprite runtime engine: load a sprite bundle, simulate and draw video sprites.

The public API is re-exported here; submodules with a leading underscore are
private.
"""

from .bundle import Bundle, load_bundle
from .errors import BundleError, VspriteError

__all__ = ["Bundle", "load_bundle", "BundleError", "VspriteError"]
__version__ = "0.1.0"
