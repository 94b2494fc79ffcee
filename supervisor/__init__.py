"""Discrete-event systems and supervisory control (Ramadge–Wonham), on numpy arrays.

The generic core of fibersct: it knows nothing of robots. An :class:`Automaton` is an
immutable deterministic generator with controllable and uncontrollable events; the
algorithms are plain functions over automata.
"""

from supervisor.automaton import Automaton
from supervisor.composition import product, sync
from supervisor.determinization import determinize
from supervisor.errors import FormatError, ModelError, StateLimitError, SupervisorError
from supervisor.genfile import read_gen, write_gen
from supervisor.interchange import from_json, to_dot, to_json
from supervisor.isomorphism import isomorphic, isomorphism_map
from supervisor.languages import (
    complement,
    concatenation,
    kleene_star,
    language_equal,
    language_included,
    prefix_closure,
    union,
)
from supervisor.minimization import minimize
from supervisor.modular import LocalModular, is_nonconflicting, local_modular_supcon
from supervisor.observability import is_observable, observability_violation
from supervisor.observation import is_normal, observable_events, supconnorm, supnorm
from supervisor.observer import is_observer, observer_violation
from supervisor.projection import project
from supervisor.reachability import accessible, coaccessible, trim
from supervisor.reduction import localize, supreduce
from supervisor.synthesis import is_controllable, is_nonblocking, supcon

__all__ = [
    "Automaton", "accessible", "coaccessible", "trim", "sync", "product", "supcon",
    "is_controllable", "is_nonblocking", "minimize", "language_equal", "language_included",
    "project", "complement", "prefix_closure", "union", "concatenation", "kleene_star",
    "determinize", "isomorphic", "isomorphism_map", "is_normal", "observable_events",
    "supnorm", "supconnorm", "is_observer", "observer_violation", "is_observable",
    "observability_violation", "supreduce", "localize", "is_nonconflicting",
    "local_modular_supcon", "LocalModular",
    "read_gen", "write_gen", "to_json",
    "from_json",
    "to_dot",
    "ModelError", "StateLimitError", "FormatError", "SupervisorError",
]
__version__ = "0.1.0"
