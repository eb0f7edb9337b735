"""``__version__``: the installed version of brdffit, from the package metadata.

A leaf module (it imports no other brdffit module), so that the package top,
the fitter's JSON and ``brdffit --version`` all read the version from one place.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("brdffit")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0"
