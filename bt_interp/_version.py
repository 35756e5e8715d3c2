"""The version of bt_interp (`bt_interp.__version__`), in a module of its own so that a module
of the package can read it without importing the package's public face."""

__version__ = "0.1.0"
