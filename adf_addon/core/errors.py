"""Error types raised by the ADF core.

Every failure a user can cause (bad mesh, bad parameter, bad file) raises a
subclass of :class:`ADFError` with a one-line message that says what was wrong
and what to do, so the CLI and the Blender operator can show it verbatim.
"""


class ADFError(Exception):
    """Base class of all user-facing ADF errors."""


class MeshError(ADFError):
    """The input mesh cannot be turned into a distance field."""


class ParameterError(ADFError):
    """A build, render or storage parameter is out of range."""


class StorageError(ADFError):
    """A saved ADF is truncated, foreign, of another version or inconsistent."""


class BudgetError(ADFError):
    """The memory budget cannot hold even the coarsest ADF."""
