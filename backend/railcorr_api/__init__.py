"""RailCorr service: REST API, result archive and job bookkeeping.

This package never imports the FE solver (``railcorr.studies``, numba): the
API process only needs the study schema, the result containers and the solver
version. The Celery worker (``railcorr_worker``) is the only place that runs
studies.
"""
