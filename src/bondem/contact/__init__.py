"""Contact laws for non-bonded pairs and walls, composed by role (normal, damping, tangential,
rolling). ``Linear`` and ``Hertz`` are the models users build; the role modules hold the
compiled kernels."""

from .model import ContactModel, Hertz, Linear, Luding

__all__ = ["ContactModel", "Hertz", "Linear", "Luding"]
