"""One router per resource; :func:`railcorr_api.api.create_app` includes them all."""
