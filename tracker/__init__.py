"""bodydesk's engine: frames in, a tracked 3D upper body and gesture events out.

Nothing in this package imports Qt, pyqtgraph or :mod:`app` (an import-linter contract in
``pyproject.toml`` checks it, and ``tests/engine/test_layering.py`` runs that contract).
"""

__version__ = "0.1.0"
