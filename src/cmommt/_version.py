"""The package version, in a module of its own so that any layer can import it.

``cmommt/__init__.py`` re-exports it; modules inside the package import it from here, so
that no module depends on the package's ``__init__`` (which would sit above everything).
"""

__version__ = "0.1.0"
