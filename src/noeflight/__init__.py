"""noeflight: automatic nap-of-the-earth obstacle-avoidance guidance and control.

After V. H. L. Cheng and T. Lam, "Automatic Guidance and Control for Helicopter Obstacle
Avoidance", NASA Ames Research Center.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("noeflight")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
