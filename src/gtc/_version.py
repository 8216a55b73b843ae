"""gtc's version: the installed distribution's, "0+unknown" in a source tree without install.

Its own module at the bottom of the layers, so that gtc._results_dir (which writes it
into every manifest) reads it without importing the gtc package facade above it."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("gtc")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0+unknown"
