"""Solvers working on an assembled :class:`railcorr.fe.model.FEModel`."""
