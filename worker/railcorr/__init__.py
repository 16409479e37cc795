"""RailCorr solver: a pure FE library for short pitch rail corrugation studies.

No web or database code lives here; the backend and the Celery worker wrap it.
"""

__version__ = "0.1.0"
SOLVER_VERSION = __version__
