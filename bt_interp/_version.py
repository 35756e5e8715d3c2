"""The version of bt_interp (`bt_interp.__version__`), in a module of its own so that a module
of the package can read it without importing the package's public face.  The one place the
version is written: pyproject.toml reads it (`[tool.setuptools.dynamic]`), `btrun --version`,
SARIF logs and campaign keys print it, CHANGELOG.md's top entry and the docs' pinned tags
(`rev: v...`, `@v...`) name it (tests/test_release.py)."""

__version__ = "0.2.0"
