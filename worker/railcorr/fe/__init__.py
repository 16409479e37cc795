"""The FE core: beam / spring / rigid-body elements, sparse assembly, sections, the FEModel."""

from .model import FAMILY_NAMES, FEModel

__all__ = ["FEModel", "FAMILY_NAMES"]
