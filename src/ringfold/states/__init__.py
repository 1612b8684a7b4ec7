"""Every stable state of a ring and how they connect (SPEC 8).

Modules: :mod:`~ringfold.states.state` (states, catalogs, barriers as data; telling
states apart up to the ring's symmetries), :mod:`~ringfold.states.branches` (unloaded
states on computed branches), :mod:`~ringfold.states.rod` (the symmetric rod model's
states).
"""

from .state import Barrier, Stability, State, StateCatalog, same_state

__all__ = ["Barrier", "Stability", "State", "StateCatalog", "same_state"]
