"""Generic orchestrator test FMU: a subclass without methods (like the project's controller
FMUs); its module namespace is referenced by the module only."""
from orch_thin_base import ThinBase


class Thin(ThinBase):
    pass
