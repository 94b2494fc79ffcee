"""libFAUDES ``.gen`` files: the token format of Generator and System objects.

A file is a ``<Generator>`` (or ``<System>``) element holding, in this order, the sections
``<Alphabet>``, ``<States>``, ``<TransRel>``, ``<InitStates>`` and ``<MarkedStates>``. The
generator's name is either a quoted string right after the opening tag (the classic layout)
or a ``name="..."`` attribute (the layout of libFAUDES 2.3x). Events may carry a flag token
such as ``+C+`` (controllable); states are symbolic names, bare indices, ``name#index``
pairs, or ``<Consecutive> first last </Consecutive>`` index ranges. ``%`` starts a comment.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from supervisor.automaton import Automaton
from supervisor.budget import StateBudget
from supervisor.errors import FormatError

__all__ = ["read_gen", "write_gen", "parse_gen"]

_SECTIONS = ("Alphabet", "States", "TransRel", "InitStates", "MarkedStates")
_TOKEN = re.compile(
    r'(?P<comment>%[^\n]*)|(?P<string>"[^"\n]*")|(?P<tag><[^>\n]*>)|(?P<word>[^\s<>"%]+)'
    r'|(?P<space>\s+)|(?P<other>.)')
_SYMBOL = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-\[\]\(\)\{\}:,;!?@$&*/|=~^']*$")


@dataclass
class _Token:
    kind: str  # "begin", "end", "empty", "string", "int", "flags", "word"
    value: str
    line: int
    attrs: dict | None = None


def _tokens(text: str, path: str) -> list[_Token]:
    tokens, line = [], 1
    for match in _TOKEN.finditer(text):
        kind, value = match.lastgroup, match.group()
        if kind == "other":
            raise FormatError(path, line, f"unexpected character {value!r}")
        if kind == "tag":
            body = value[1:-1].strip()
            if body.startswith("/"):
                tokens.append(_Token("end", body[1:].strip(), line))
            else:
                empty = body.endswith("/")
                body = body[:-1] if empty else body
                parts = body.split(None, 1)
                if not parts:
                    raise FormatError(path, line, f"malformed tag {value!r}")
                attrs = dict(re.findall(r'(\w+)\s*=\s*"([^"]*)"',
                                        parts[1] if len(parts) > 1 else ""))
                tokens.append(_Token("empty" if empty else "begin", parts[0], line, attrs))
        elif kind == "string":
            tokens.append(_Token("string", value[1:-1], line))
        elif kind == "word":
            if re.fullmatch(r"\d+", value):
                tokens.append(_Token("int", value, line))
            elif re.fullmatch(r"\+[A-Za-z]*\+", value):
                tokens.append(_Token("flags", value, line))
            else:
                tokens.append(_Token("word", value, line))
        line += value.count("\n")
    return tokens


class _Reader:
    def __init__(self, tokens: list[_Token], path: str):
        self.tokens, self.path, self.pos = tokens, path, 0

    def error(self, message: str, token: _Token | None = None):
        token = token or self.peek()
        return FormatError(self.path, token.line if token else self.last_line(), message)

    def last_line(self) -> int:
        return self.tokens[-1].line if self.tokens else 0

    def peek(self) -> _Token | None:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else None

    def next(self) -> _Token:
        token = self.peek()
        if token is None:
            raise FormatError(self.path, self.last_line(), "unexpected end of file")
        self.pos += 1
        return token

    def section(self, name: str) -> list[_Token]:
        """The tokens of section ``name`` (nested Consecutive elements kept as tokens)."""
        token = self.next()
        if token.kind == "empty" and token.value == name:
            return []
        if token.kind != "begin" or token.value != name:
            raise self.error(f"missing section <{name}> (found {token.value!r})", token)
        body: list[_Token] = []
        while True:
            token = self.next()
            if token.kind == "end" and token.value == name:
                return body
            if token.kind in ("begin", "end", "empty") and token.value != "Consecutive":
                raise self.error(f"unexpected <{token.value}> inside <{name}>", token)
            body.append(token)


def parse_gen(text: str, path: str = "<string>") -> Automaton:
    """Parse the text of a ``.gen`` file (see :func:`read_gen`)."""
    reader = _Reader(_tokens(text, path), path)
    first = reader.peek()
    if first is None:
        raise FormatError(path, 0, "empty file: expected <Generator>")
    head = reader.next()
    if head.kind != "begin" or head.value not in ("Generator", "System"):
        raise reader.error(f"expected <Generator>, found {head.value!r}", head)
    name = (head.attrs or {}).get("name", "")
    following = reader.peek()
    if following is not None and following.kind == "string":
        name = reader.next().value

    # alphabet and flags
    events: list[str] = []
    controllable: list[bool] = []
    flagged: set[int] = set()
    for token in reader.section("Alphabet"):
        if token.kind == "flags":
            if not events:
                raise reader.error(f"flags {token.value} before any event", token)
            if len(events) - 1 in flagged:
                raise reader.error(f"event {events[-1]!r} has a second attribute "
                                   f"{token.value}: one +flags+ token per event", token)
            flagged.add(len(events) - 1)
            controllable[-1] = "C" in token.value
        elif token.kind in ("word", "string", "int"):
            if token.value in events:
                raise reader.error(f"event {token.value!r} declared twice", token)
            events.append(token.value)
            controllable.append(False)
        else:
            raise reader.error(f"unexpected token {token.value!r} in <Alphabet>", token)
    event_index = {e: i for i, e in enumerate(events)}

    # states: faudes index -> name (or None)
    state_name: dict[int, str | None] = {}
    by_name: dict[str, int] = {}
    body = reader.section("States")
    budget = StateBudget("read_gen")
    highest = 0

    def declare(index: int, label: str | None, token: _Token) -> None:
        nonlocal highest
        if index in state_name:
            first = state_name[index]
            raise reader.error(f"state index {index} declared twice ({token.value!r} after "
                               f"{first if first is not None else index!r})", token)
        state_name[index] = label
        highest = max(highest, index)

    i = 0
    while i < len(body):
        token = body[i]
        if token.kind == "begin" and token.value == "Consecutive":
            if (i + 3 >= len(body) or body[i + 1].kind != "int" or body[i + 2].kind != "int"
                    or body[i + 3].kind != "end"
                    or int(body[i + 1].value) > int(body[i + 2].value)):
                raise reader.error("malformed <Consecutive> range", token)
            low, high = int(body[i + 1].value), int(body[i + 2].value)
            budget.check(len(state_name) + high - low + 1)
            for index in range(low, high + 1):
                declare(index, None, body[i + 1])
            i += 4
            continue
        if token.kind == "int":
            declare(int(token.value), None, token)
        elif token.kind in ("word", "string"):
            label, _, explicit = token.value.partition("#")
            if explicit and not explicit.isdigit():
                raise reader.error(f"malformed state {token.value!r}", token)
            index = int(explicit) if explicit else highest + 1
            if label in by_name:
                raise reader.error(f"state {label!r} declared twice", token)
            declare(index, label, token)
            by_name[label] = index
        else:
            raise reader.error(f"unexpected token {token.value!r} in <States>", token)
        i += 1

    def state_of(token: _Token, where: str) -> int:
        if token.kind == "int" and int(token.value) in state_name:
            return int(token.value)
        if token.kind in ("word", "string") and token.value in by_name:
            return by_name[token.value]
        raise reader.error(f"{where} refers to undeclared state {token.value!r}", token)

    body = reader.section("TransRel")
    if len(body) % 3:
        raise reader.error("<TransRel> must hold (state event state) triples", body[-1])
    triples = []
    seen: dict[tuple[int, int], tuple[int, int]] = {}
    for k in range(0, len(body), 3):
        s_tok, e_tok, d_tok = body[k:k + 3]
        s = state_of(s_tok, "transition")
        if e_tok.value not in event_index or e_tok.kind not in ("word", "string", "int"):
            raise reader.error(f"transition uses undeclared event {e_tok.value!r}", e_tok)
        e = event_index[e_tok.value]
        d = state_of(d_tok, "transition")
        if (s, e) in seen and seen[(s, e)][0] != d:
            raise reader.error(
                f"nondeterministic: state {s_tok.value!r} has two transitions on event "
                f"{e_tok.value!r}", s_tok)
        seen[(s, e)] = (d, s_tok.line)
        triples.append((s, e, d))
    inits = [state_of(t, "<InitStates>") for t in reader.section("InitStates")]
    marks = [state_of(t, "<MarkedStates>") for t in reader.section("MarkedStates")]
    end = reader.next()
    if end.kind != "end" or end.value != head.value:
        raise reader.error(f"expected </{head.value}>, found {end.value!r}", end)
    trailing = reader.peek()
    if trailing is not None:
        raise reader.error(f"unexpected {trailing.value!r} after </{head.value}>")
    if len(set(inits)) > 1:
        raise FormatError(path, head.line, "several initial states: a deterministic "
                                           "automaton has one")

    order = sorted(state_name)
    position = {index: k for k, index in enumerate(order)}
    labels = [str(index) if state_name[index] is None else str(state_name[index])
              for index in order]
    if not inits:  # no initial state: the empty language
        return Automaton.empty(events, controllable).renamed(name)
    marked = np.zeros(len(order), dtype=bool)
    marked[[position[m] for m in marks]] = True
    src = np.array([position[s] for s, _, _ in triples], dtype=np.int64)
    dst = np.array([position[d] for _, _, d in triples], dtype=np.int64)
    event = np.array([e for _, e, _ in triples], dtype=np.int64)
    return Automaton(len(order), events, np.array(controllable, bool), src, event, dst,
                     marked, position[inits[0]], state_labels=labels, name=name)


def read_gen(path: str | PathLike) -> Automaton:
    """Read a libFAUDES ``.gen`` file (Generator or System).

    Controllability comes from the ``+C+`` flags of a System; the events of a plain Generator
    are uncontrollable. States keep their names as ``state_labels`` (bare indices become their
    decimal text). A file without an initial state gives the empty automaton.

    Raises
    ------
    FormatError
        With the file name and line: unknown token, missing section, transition to an
        undeclared state or event, nondeterminism, several initial states.

    Examples
    --------
    >>> import tempfile, os
    >>> m = Automaton.from_transitions([("I", "start", "W"), ("W", "end", "I")], "I", ["I"],
    ...                                controllable=["start"], name="machine")
    >>> path = os.path.join(tempfile.mkdtemp(), "machine.gen")
    >>> write_gen(m, path)
    >>> read_gen(path).controllable_events
    ('start',)
    """
    path = Path(path)
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[:error.start].count(b"\n") + 1
        raise FormatError(str(path), line, f"not UTF-8 text (byte 0x{data[error.start]:02x}); "
                                           "a .gen file is text") from None
    return parse_gen(text, str(path))


def _state_names(automaton: Automaton) -> list[str]:
    labels = automaton.state_labels
    if labels is not None and len(set(labels)) == len(labels) and all(
            _SYMBOL.match(label) for label in labels):
        return list(labels)
    return [str(k + 1) for k in range(automaton.n_states)]


def _rows(items: list[str], per_line: int) -> str:
    return "\n".join(" ".join(items[k:k + per_line]) for k in range(0, len(items), per_line))


def format_gen(automaton: Automaton) -> str:
    """The text of the ``.gen`` file of ``automaton`` (see :func:`write_gen`)."""
    for e in automaton.events:
        if not _SYMBOL.match(e):
            raise ValueError(f"event name {e!r} is not a libFAUDES symbol (letters, digits, _)")
    names = _state_names(automaton)
    alphabet = []
    for e, c in zip(automaton.events, automaton.controllable.tolist()):
        alphabet.append(f"{e} +C+" if c else e)
    out = ["<Generator>", f'"{automaton.name or "generator"}"', "", "<Alphabet>",
           _rows(alphabet, 8), "</Alphabet>", "", "<States>", _rows(names, 10), "</States>", "",
           "<TransRel>"]
    out += [f"{names[s]} {automaton.events[e]} {names[d]}" for s, e, d in zip(
        automaton.src.tolist(), automaton.event.tolist(), automaton.dst.tolist())]
    out += ["</TransRel>", "", "<InitStates>"]
    if automaton.n_states:
        out.append(names[automaton.init])
    out += ["</InitStates>", "", "<MarkedStates>",
            _rows([names[k] for k in np.flatnonzero(automaton.marked)], 10),
            "</MarkedStates>", "", "</Generator>", ""]
    return "\n".join(line for line in out)


def write_gen(automaton: Automaton, path: str | PathLike) -> None:
    """Write ``automaton`` as a libFAUDES System file (``+C+`` on controllable events).

    State labels are written as names when they are valid, distinct libFAUDES symbols, else
    states are written by index (1-based, as libFAUDES numbers them).
    """
    Path(path).write_text(format_gen(automaton))
