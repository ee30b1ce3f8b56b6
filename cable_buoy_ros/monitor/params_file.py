"""Read a ROS 2 parameters file (``--params-file`` YAML) without ROS.

:func:`load_params_file` returns the flat, dotted ``name -> value`` mapping a node
would receive from the file, so the CLI and tests read the same files the
``mooring_monitor`` node does.  The accepted layout is the one rcl parses::

    mooring_monitor:            # or /mooring_monitor, /ns/mooring_monitor, /**, ...
      ros__parameters:
        cable:
          length: 40.0          # nested ...
        buoy.mass: 50.0         # ... or dotted names

Namespaces may also be nested mapping levels (``ns: {mooring_monitor: {ros__parameters:
...}}``), and section names may contain wildcards (``**`` any number of name tokens,
``*`` one token).  All sections that match the node are merged in file order, later
values winning: that is what rcl/rclpy (Jazzy) do with ``--ros-args --params-file``, so
the usual layout (``/**`` first, then ``mooring_monitor``) gives node-specific values
precedence, while a ``/**`` section placed *after* the node's section overrides it.
(``ros2 param load`` differs: it always applies ``/**`` first.)

Only the file's structure is checked here; parameter names and values are
validated by :mod:`cable_buoy_ros.physics` (and by the node).
"""

from __future__ import annotations

import os
import re
from typing import Any

import yaml

from cable_buoy_ros.physics import ParameterError

__all__ = ["ParamsFileError", "load_params_file", "parameters_from_yaml", "MAX_YAML_BYTES"]

PARAMETERS_KEY = "ros__parameters"


class ParamsFileError(ValueError):
    """The params file is missing, is not YAML, or has no parameters for the node."""


class _Loader(yaml.SafeLoader):
    """SafeLoader whose implicit int and float types are the ones rcl's parser uses.

    PyYAML follows YAML 1.1: ``1e5`` and ``3.1e6`` (no dot or unsigned exponent)
    would be strings, ``1_000`` and ``1:20`` integers.  rcl reads the first two as
    doubles and the last two as strings, and so does this loader.

    It refuses aliases (``*name``), as rcl's parser does ("Will not support aliasing"):
    a few hundred bytes of nested aliases expand to more than any memory holds.
    """

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            raise yaml.composer.ComposerError(
                None, None, "aliases (*name) are not supported, as in rcl",
                self.peek_event().start_mark)
        return super().compose_node(parent, index)


_IMPLICIT_NUMBERS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")
_Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag not in _IMPLICIT_NUMBERS]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:int",
    re.compile(r"^(?:[-+]?0[0-7]+|[-+]?(?:0|[1-9][0-9]*)|[-+]?0x[0-9a-fA-F]+)$"),
    list("-+0123456789"),
)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?[0-9]+\.[0-9]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?[0-9]+[eE][-+]?[0-9]+
                  |[-+]?\.[0-9]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def _load_yaml(text: str):
    """The document of ``text`` read by :class:`_Loader`; any refusal is a YAMLError.

    Besides its syntax errors, a loader's constructors fail on explicit tags whose value
    they cannot read, each in its own way (``!!float abc`` ValueError, ``!!float ""``
    IndexError, ``!!bool maybe`` KeyError, ``!!timestamp ""`` AttributeError), on an
    integer of more digits than Python converts (ValueError), and on nesting deeper than
    the interpreter's stack (RecursionError): the text is untrusted (a topic's message),
    so whatever they raise means it cannot be read.
    """
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - SafeLoader subclass
    except yaml.YAMLError:
        raise
    except RecursionError:
        raise yaml.YAMLError("nested too deeply") from None
    except Exception as exc:  # noqa: BLE001 -- see above
        raise yaml.YAMLError(f"a value cannot be read ({type(exc).__name__}: {exc})") \
            from None


def _one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


MAX_YAML_BYTES = 16384
"""Largest ``buoy_parameters`` message accepted (UTF-8 bytes)."""


def parameters_from_yaml(text: str, max_bytes: int = MAX_YAML_BYTES) -> dict[str, Any]:
    """Parse a ``buoy_parameters`` message: a flat YAML mapping of dotted names -> scalars.

    Numbers are read as rcl reads them (the loader of the params files).
    Raises ParameterError (one line) if the text exceeds ``max_bytes``, is not
    YAML, is not a mapping, has a non-string key, or a value that is not a
    scalar (bool, int, float, string).  Names and values are validated later
    by the physics core.
    """
    if not isinstance(text, str):
        raise ParameterError(f"parameters message must be text, not {type(text).__name__}")
    size = len(text.encode("utf-8"))
    if size > max_bytes:
        raise ParameterError(f"parameters message of {size} bytes exceeds the limit of "
                             f"{max_bytes} bytes")
    try:
        data = _load_yaml(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"malformed YAML: {_one_line(exc)}") from None
    if not isinstance(data, dict):
        kind = "empty" if data is None else type(data).__name__
        raise ParameterError(f"parameters YAML must be a mapping of names to values, got {kind}")
    if not data:
        raise ParameterError("parameters YAML mapping is empty")
    for key, value in data.items():
        if not isinstance(key, str):
            raise ParameterError(f"parameter name {key!r} is not a string")
        if not isinstance(value, (int, float, str)):        # bool is an int
            raise ParameterError(f"{key} = {_one_line(repr(value), 60)} is not a scalar value")
    return dict(data)


def _tokens(name: str) -> list[str]:
    return [token for token in name.split("/") if token]


def _fqn(tokens: list[str]) -> str:
    return "/" + "/".join(tokens)


def _is_wildcard(tokens: list[str]) -> bool:
    return any(token in ("*", "**") for token in tokens)


def _match(pattern: list[str], name: list[str]) -> bool:
    """rcl wildcard match of node-name tokens: ``*`` one token, ``**`` zero or more."""
    if not pattern:
        return not name
    head, rest = pattern[0], pattern[1:]
    if head == "**":
        return any(_match(rest, name[i:]) for i in range(len(name) + 1))
    if not name:
        return False
    return (head == "*" or head == name[0]) and _match(rest, name[1:])


def _applies(pattern: list[str], node_name: str) -> bool:
    """Does a section named by ``pattern`` apply to ``node_name``?

    A fully qualified ``node_name`` (``/ns/name``) is matched exactly (with
    wildcards); a bare ``name`` matches that node in any namespace.
    """
    if "/" in node_name:
        return _match(pattern, _tokens(node_name))
    return bool(pattern) and pattern[-1] in (node_name, "*", "**")


def _sections(tree: dict, prefix: list[str], found: list, dead_ends: list) -> None:
    """Collect (tokens, ros__parameters value) pairs; note mappings without parameters."""
    for key, value in tree.items():
        if not isinstance(key, str):
            continue
        tokens = prefix + _tokens(key)
        if isinstance(value, dict) and PARAMETERS_KEY in value:
            found.append((tokens, value[PARAMETERS_KEY]))
        elif isinstance(value, dict) and value:
            dead_ends.append(tokens)
            _sections(value, tokens, found, dead_ends)
        else:
            dead_ends.append(tokens)


def _flatten(tree: dict, prefix: str, out: dict, where: str) -> None:
    for key, value in tree.items():
        if not isinstance(key, str) or not key:
            raise ParamsFileError(
                f"{where}: parameter name {key!r} under {prefix or PARAMETERS_KEY!r} "
                "is not a non-empty string")
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            _flatten(value, name, out, where)
        else:
            out.pop(name, None)  # a name given twice: the later one wins, as in rcl
            out[name] = value


def load_params_file(path: str | os.PathLike, node_name: str = "mooring_monitor") -> dict:
    """Flat ``{dotted name: value}`` of ``node_name``'s ``ros__parameters`` in ``path``.

    ``node_name`` is a bare node name (matches the node in any namespace) or a
    fully qualified one (``/ns/mooring_monitor``).  Values are returned as parsed,
    with rcl's typing of plain scalars (ints stay ints, ``1e5`` is a float).

    Raises :class:`ParamsFileError`, with a one-line message naming the file, if the
    file cannot be read, is not valid YAML, its top level is not a mapping, or it has
    no ``ros__parameters`` for the node (or several namespaced sections match a bare
    ``node_name``).
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as stream:
            text = stream.read()
    except FileNotFoundError:
        raise ParamsFileError(f"{path}: params file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or _one_line(exc)
        raise ParamsFileError(f"{path}: cannot read params file: {reason}") from None
    try:
        tree = _load_yaml(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = exc.problem or exc.context or "invalid YAML"
        raise ParamsFileError(f"{path}: YAML syntax error{where}: {_one_line(problem)}") \
            from None
    except yaml.YAMLError as exc:
        raise ParamsFileError(f"{path}: YAML syntax error: {_one_line(exc)}") from None

    if not isinstance(tree, dict):
        kind = "empty" if tree is None else f"a {type(tree).__name__}"
        raise ParamsFileError(
            f"{path}: top level of a params file must be a mapping of node names, "
            f"the file is {kind}")

    found: list = []
    dead_ends: list = []
    _sections(tree, [], found, dead_ends)
    matching = [(tokens, params) for tokens, params in found if _applies(tokens, node_name)]
    specific = [(t, p) for t, p in matching if not _is_wildcard(t)]
    if not specific:
        # A section named for the node but without ros__parameters is an error even
        # when a /** section would otherwise apply.
        stray = [t for t in dead_ends if _applies(t, node_name)
                 and (not _is_wildcard(t) or not matching)]
        if stray:
            raise ParamsFileError(
                f"{path}: section {_fqn(stray[0])} has no {PARAMETERS_KEY} "
                f"(expected {_fqn(stray[0])}: {{{PARAMETERS_KEY}: {{...}}}})")
    if not matching:
        sections = ", ".join(_fqn(tokens) for tokens, _ in found) or "none"
        raise ParamsFileError(
            f"{path}: no {PARAMETERS_KEY} for node {node_name!r} "
            f"(sections with parameters: {sections})")
    names = sorted({_fqn(t) for t, _ in specific})
    if len(names) > 1:
        raise ParamsFileError(
            f"{path}: several sections match node {node_name!r} ({', '.join(names)}): "
            "pass the fully qualified node name")

    merged: dict[str, Any] = {}
    for tokens, params in matching:
        where = f"{path}: {_fqn(tokens)}"
        if params is None:
            continue
        if not isinstance(params, dict):
            raise ParamsFileError(
                f"{where}: {PARAMETERS_KEY} must be a mapping of parameter names, "
                f"not a {type(params).__name__}")
        section: dict[str, Any] = {}
        _flatten(params, "", section, where)
        merged.update(section)
    return merged
