"""leafspring: parabolic leaf springs from beam FE to wagon ride.

The subpackages live in the repository's top-level folders and are installed
under this namespace: :mod:`leafspring.fem`, :mod:`leafspring.contact`,
:mod:`leafspring.vehicle`, :mod:`leafspring.gap`.
"""
import logging

from . import _aliases

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
_aliases.install()  # the module names of the flat fem/ and vehicle/ layouts, for one release
