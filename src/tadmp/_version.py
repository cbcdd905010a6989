"""The package's version, read by the package face, the command line and the model file."""

__version__ = "0.1.0"
