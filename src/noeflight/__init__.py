"""noeflight: automatic nap-of-the-earth obstacle-avoidance guidance and control.

After V. H. L. Cheng and T. Lam, "Automatic Guidance and Control for Helicopter Obstacle
Avoidance", NASA Ames Research Center.

Importing the package does nothing else: no file is read or written (the numba cache is set
up by the jitted modules themselves, ``noeflight._jit``).
"""

from __future__ import annotations

from noeflight._version import __version__

__all__ = ["__version__"]
