"""JSON interchange and Graphviz export."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from supervisor.automaton import Automaton
from supervisor.errors import ModelError

__all__ = ["to_json", "from_json", "to_dot"]

_FORMAT = "fibersct.automaton/1"


def to_json(automaton: Automaton) -> str:
    """A JSON document of the automaton: alphabet with controllability, observability and
    forcibility, states, transitions.

    Transitions are ``[src, event, dst]`` index triples (events index ``events``).

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"])
    >>> from_json(to_json(a)).n_transitions
    1
    """
    document: dict[str, Any] = {
        "format": _FORMAT,
        "name": automaton.name,
        "events": list(automaton.events),
        "controllable": automaton.controllable.tolist(),
        "observable": automaton.observable.tolist(),
        "forcible": automaton.forcible.tolist(),
        "n_states": automaton.n_states,
        "init": automaton.init,
        "marked": np.flatnonzero(automaton.marked).tolist(),
        "transitions": np.stack([automaton.src, automaton.event, automaton.dst], 1).tolist(),
    }
    if automaton.state_labels is not None:
        document["state_labels"] = list(automaton.state_labels)
    return json.dumps(document)


def from_json(text: str | bytes | dict) -> Automaton:
    """Read an automaton written by :func:`to_json`.

    Raises
    ------
    ModelError
        When a key is missing or the document describes no valid deterministic automaton.
    """
    document = json.loads(text) if isinstance(text, (str, bytes)) else dict(text)
    if document.get("format") != _FORMAT:
        raise ModelError(f"not a {_FORMAT} document (format={document.get('format')!r})")
    try:
        n = int(document["n_states"])
        triples = np.asarray(document["transitions"], dtype=np.int64).reshape(-1, 3)
        marked = np.zeros(n, dtype=bool)
        marked[np.asarray(document["marked"], dtype=np.int64)] = True
        return Automaton(n, document["events"], document["controllable"], triples[:, 0],
                         triples[:, 1], triples[:, 2], marked, document["init"],
                         state_labels=document.get("state_labels"),
                         name=document.get("name", ""),
                         observable=document.get("observable"),
                         forcible=document.get("forcible"))
    except KeyError as missing:
        raise ModelError(f"automaton document lacks the key {missing}") from None
    except IndexError as error:
        raise ModelError(f"automaton document refers to an unknown state: {error}") from None


def _quote(text: str) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_dot(automaton: Automaton, max_states: int = 2000) -> str:
    """Graphviz ``dot`` text: marked states doubled, uncontrollable events dashed.

    Raises ``ValueError`` past ``max_states`` (a drawing of more states is unreadable).

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1)], 0, [1], ["a"])
    >>> print(to_dot(a).splitlines()[0])
    digraph automaton {
    """
    if automaton.n_states > max_states:
        raise ValueError(f"{automaton.n_states:,} states is too many to draw "
                         f"(max_states={max_states:,})")
    lines = ["digraph automaton {", "  rankdir=LR;", '  start [shape=point, label=""];']
    for q in range(automaton.n_states):
        shape = "doublecircle" if automaton.marked[q] else "circle"
        lines.append(f"  s{q} [shape={shape}, label={_quote(automaton.state_label(q))}];")
    if automaton.n_states:
        lines.append(f"  start -> s{automaton.init};")
    for s, e, d in zip(automaton.src.tolist(), automaton.event.tolist(), automaton.dst.tolist()):
        style = "" if automaton.controllable[e] else ", style=dashed"
        lines.append(f"  s{s} -> s{d} [label={_quote(automaton.events[e])}{style}];")
    lines.append("}")
    return "\n".join(lines) + "\n"
