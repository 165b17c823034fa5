"""The ``--where`` filter language, compiled to a parametrised SQL condition.

Grammar (keywords in any case)::

    expr    := and ("or" and)*
    and     := not ("and" not)*
    not     := "not" not | "(" expr ")" | test
    test    := operand (("=" | "!=" | "<>" | "<" | "<=" | ">" | ">=") operand
                       | ["not"] "like" operand
                       | ["not"] "in" "(" operand ("," operand)* ")"
                       | "is" ["not"] "null")
    operand := field | number | 'quoted string' | true | false
    field   := dotted.name | "double-quoted name"

Fields are looked up in a table the caller gives (field name → SQL expression), so user text never
reaches the SQL: names become the caller's expressions and values become ``?`` parameters. An
unknown field or a syntax error is an :class:`~orchestrator.errors.InputError` naming it (with
close matches for a field).
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from typing import Any, Mapping

from orchestrator.errors import InputError

_TOKEN = re.compile(
    r"""\s*(?:
      (?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
    | '(?P<string>(?:[^']|'')*)'
    | "(?P<quoted>(?:[^"]|"")+)"
    | (?P<op><=|>=|!=|<>|=|<|>|\(|\)|,)
    | (?P<name>[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+)*)
    )""",
    re.VERBOSE,
)
_KEYWORDS = frozenset({"and", "or", "not", "like", "in", "is", "null", "true", "false"})
_COMPARISONS = {"=": "=", "!=": "!=", "<>": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}


@dataclass(frozen=True)
class Token:
    kind: str  # number, string, field, op, keyword, end
    text: str
    value: Any
    position: int


@dataclass
class Condition:
    """A compiled filter: ``WHERE {sql}`` with ``params``; ``fields`` are the names it uses."""

    sql: str
    params: list[Any]
    fields: list[str] = field(default_factory=list)


def compile_where(text: str, fields: Mapping[str, str]) -> Condition:
    """Compile the filter ``text`` against ``fields`` (field name → trusted SQL expression).

    Raises
    ------
    InputError
        On a syntax error (with the position) or a field that is not in ``fields``.
    """
    parser = _Parser(text, tokenize(text), fields)
    sql = parser.expression()
    parser.expect_end()
    return Condition(sql, parser.params, parser.used)


def resolve_field(name: str, fields: Mapping[str, str]) -> str:
    """The SQL expression of field ``name``; an unknown name is an InputError listing close matches."""
    try:
        return fields[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(fields), n=5, cutoff=0.6)
        hint = f"; close matches: {', '.join(close)}" if close else f"; {len(fields)} fields are known"
        raise InputError(f"unknown field '{name}'{hint} (see `grainflow runs show RUN` for a run's fields)") from None


def tokenize(text: str) -> list[Token]:
    """Split ``text`` into tokens; a character that starts no token is an InputError."""
    tokens: list[Token] = []
    position = 0
    while text[position:].strip():
        match = _TOKEN.match(text, position)
        if match is None:
            start = len(text) - len(text[position:].lstrip())
            raise _syntax(text, start, f"unexpected character {text[start]!r}")
        start = match.start(match.lastgroup)
        kind, raw = match.lastgroup, match.group(match.lastgroup)
        if kind == "number":
            tokens.append(Token("number", raw, _number(raw), start))
        elif kind == "string":
            tokens.append(Token("string", raw, raw.replace("''", "'"), start))
        elif kind == "quoted":
            tokens.append(Token("field", raw, raw.replace('""', '"'), start))
        elif kind == "name" and raw.lower() in _KEYWORDS:
            tokens.append(Token("keyword", raw, raw.lower(), start))
        else:
            tokens.append(Token("field" if kind == "name" else "op", raw, raw, start))
        position = match.end()
    tokens.append(Token("end", "", None, len(text)))
    return tokens


def _number(text: str) -> int | float:
    try:
        return int(text)
    except ValueError:
        return float(text)


def _syntax(text: str, position: int, message: str) -> InputError:
    return InputError(f"--where: {message} at position {position + 1}:\n  {text}\n  {' ' * position}^")


class _Parser:
    """Recursive descent over the tokens, one method per rule of the grammar."""

    def __init__(self, text: str, tokens: list[Token], fields: Mapping[str, str]) -> None:
        self.text, self.tokens, self.fields = text, tokens, fields
        self.index = 0
        self.params: list[Any] = []
        self.used: list[str] = []

    # token stream ----------------------------------------------------------------------------
    @property
    def current(self) -> Token:
        return self.tokens[self.index]

    def accept(self, kind: str, value: Any = None) -> bool:
        token = self.current
        if token.kind == kind and (value is None or token.value == value):
            self.index += 1
            return True
        return False

    def fail(self, expected: str) -> InputError:
        token = self.current
        found = "the end of the filter" if token.kind == "end" else repr(token.text)
        return _syntax(self.text, token.position, f"expected {expected}, found {found}")

    def expect(self, kind: str, value: Any, expected: str) -> None:
        if not self.accept(kind, value):
            raise self.fail(expected)

    def expect_end(self) -> None:
        if self.current.kind != "end":
            raise self.fail("'and', 'or' or the end of the filter")

    # rules ------------------------------------------------------------------------------------
    def expression(self) -> str:
        parts = [self.conjunction()]
        while self.accept("keyword", "or"):
            parts.append(self.conjunction())
        return parts[0] if len(parts) == 1 else "(" + " OR ".join(parts) + ")"

    def conjunction(self) -> str:
        parts = [self.negation()]
        while self.accept("keyword", "and"):
            parts.append(self.negation())
        return parts[0] if len(parts) == 1 else "(" + " AND ".join(parts) + ")"

    def negation(self) -> str:
        if self.accept("keyword", "not"):
            return f"(NOT {self.negation()})"
        if self.accept("op", "("):
            inner = self.expression()
            self.expect("op", ")", "')'")
            return inner
        return self.test()

    def test(self) -> str:
        left = self.operand()
        token = self.current
        if token.kind == "op" and token.value in _COMPARISONS:
            self.index += 1
            return f"({left} {_COMPARISONS[token.value]} {self.operand()})"
        negated = self.accept("keyword", "not")
        if self.accept("keyword", "like"):
            return f"({left} {'NOT ' if negated else ''}LIKE {self.operand()})"
        if self.accept("keyword", "in"):
            self.expect("op", "(", "'(' after 'in'")
            items = [self.operand()]
            while self.accept("op", ","):
                items.append(self.operand())
            self.expect("op", ")", "',' or ')'")
            return f"({left} {'NOT ' if negated else ''}IN ({', '.join(items)}))"
        if negated:
            raise self.fail("'like' or 'in' after 'not'")
        if self.accept("keyword", "is"):
            negated = self.accept("keyword", "not")
            self.expect("keyword", "null", "'null'")
            return f"({left} IS {'NOT ' if negated else ''}NULL)"
        raise self.fail("a comparison (= != < <= > >=), 'like', 'in' or 'is null'")

    def operand(self) -> str:
        token = self.current
        if token.kind == "field":
            self.index += 1
            self.used.append(token.value)
            return resolve_field(token.value, self.fields)
        if token.kind in ("number", "string") or (token.kind == "keyword" and token.value in ("true", "false")):
            self.index += 1
            self.params.append(token.value if token.kind != "keyword" else int(token.value == "true"))
            return "?"
        raise self.fail("a field, a number or a 'quoted string'")
