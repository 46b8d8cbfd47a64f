"""Reading a study file: YAML -> plain data -> `Study`, with one-line error messages.

Every failure raises `StudyError` whose message is a single line:

    <file>: <key.path>: <what was expected>; got <value>     (a value is wrong)
    <file>:<line>:<column>: YAML syntax error: <problem>     (the text is not YAML)
    <file>: <problem>                                        (missing file, directory, empty file, ...)

Only the first problem is reported (with a count of the others), so that fixing the file goes one
step at a time.  `load_study` never raises anything but StudyError for a bad file.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from tippe_bif.study.schema import SECTIONS, Study, _did_you_mean, _KeyError, _short

MAX_STUDY_BYTES = 1 << 20

# keys users plausibly put in the wrong place: (section, key) -> hint
_MISPLACED_HINTS = {
    ("top", "lam"): "lambda is not a top parameter here; give it with 'lambdas' or 'lambda_range'",
    ("top", "lambda"): "lambda is not a top parameter here; give it with 'lambdas' or 'lambda_range'",
    ("", "lam"): "give lambda values with 'lambdas' (a list) or 'lambda_range'",
    ("", "alpha"): "top parameters go under 'top:'; did you mean 'top.alpha'?",
    ("", "mu"): "top parameters go under 'top:'; did you mean 'top.mu'?",
    ("", "rho"): "top parameters go under 'top:'; did you mean 'top.rho'?",
    ("", "eps"): "top parameters go under 'top:'; did you mean 'top.eps'?",
    ("", "jellett_L"): "did you mean 'lambda_continuation.jellett_L'?",
}


class StudyError(Exception):
    """A study file (or the output folder it asks for) is unusable.  str(err) is one line."""

    def __init__(self, message: str):
        message = " ".join(str(message).split("\n"))
        super().__init__(message)
        self.message = message


class OutputFolderError(StudyError):
    """The output folder cannot be created or written."""


# ---------------------------------------------------------------------------------------------
# YAML


class _StudyLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys and turns constructor crashes into marked errors."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode) and key_node.tag != "tag:yaml.org,2002:merge":
                    ident = (key_node.tag, key_node.value)
                    if ident in seen:
                        raise yaml.constructor.ConstructorError(
                            None, None, f"duplicate key {key_node.value!r}", key_node.start_mark
                        )
                    seen[ident] = True
        return super().construct_mapping(node, deep=deep)

    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep=deep)
        except yaml.YAMLError:
            raise
        except (ValueError, TypeError, OverflowError, ArithmeticError) as exc:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"cannot read value {_short(node.value) if isinstance(node, yaml.ScalarNode) else ''}"
                f" ({type(exc).__name__}: {exc})",
                node.start_mark,
            ) from None


# YAML 1.1 (PyYAML) reads 1e-6 as a string (it wants 1.0e-6); in YAML 1.2, and to every physicist, it is a number.
# Resolve exponent floats without a dot as floats too (the resolver of floats is per first character).
_FLOAT_WITHOUT_DOT = re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$")
for _first in "-+0123456789":
    _StudyLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_WITHOUT_DOT, [_first])


def _yaml_error_message(source: str, exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    problem = " ".join(str(problem).split())
    if mark is not None:
        return f"{source}:{mark.line + 1}:{mark.column + 1}: YAML syntax error: {problem}"
    if isinstance(exc, yaml.reader.ReaderError):
        return f"{source}: YAML syntax error: {problem} (character position {exc.position})"
    return f"{source}: YAML syntax error: {problem}"


def parse_yaml(text: str, source: str) -> Any:
    try:
        return yaml.load(text, Loader=_StudyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise StudyError(_yaml_error_message(source, exc)) from None
    except RecursionError:
        raise StudyError(f"{source}: the YAML document is nested too deeply") from None


# ---------------------------------------------------------------------------------------------
# validation messages


def _loc_text(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _allowed_keys(parent_loc) -> list[str]:
    if not parent_loc:
        return list(Study.model_fields)
    model = SECTIONS.get(".".join(str(part) for part in parent_loc if not isinstance(part, int)))
    return list(model.model_fields) if model is not None else []


_TYPE_WORDS = {
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "int_from_float": "expected an integer",
    "bool_type": "expected true or false",
    "bool_parsing": "expected true or false",
    "string_type": "expected a string",
    "list_type": "expected a list",
    "model_type": "expected a mapping (key: value)",
    "model_attributes_type": "expected a mapping (key: value)",
    "dict_type": "expected a mapping (key: value)",
    "finite_number": "expected a finite number",
}


def _error_message(err: Any) -> tuple[str, str]:
    """(key path, message) for one pydantic error."""
    loc = tuple(err.get("loc", ()))
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    value = err.get("input")
    if kind == "extra_forbidden" and loc:
        key, parent = loc[-1], loc[:-1]
        hint = _MISPLACED_HINTS.get((_loc_text(parent), key))
        allowed = _allowed_keys(parent)
        if hint:
            return _loc_text(loc), f"unknown key {_short(key)}; {hint}"
        return _loc_text(loc), f"unknown key {_short(key)}{_did_you_mean(key, allowed)}" + (
            f"; allowed: {', '.join(allowed)}" if allowed else ""
        )
    if kind == "missing":
        return _loc_text(loc), "required key is missing"
    if kind == "value_error" and isinstance(ctx.get("error"), _KeyError):
        e = ctx["error"]
        base = _loc_text(loc)
        path = (base + e.join + e.sub) if base else e.sub
        return path, e.message
    if kind in ("value_error", "assertion_error"):
        return _loc_text(loc), str(ctx.get("error", err.get("msg", "")))
    if kind in _TYPE_WORDS:
        return _loc_text(loc), f"{_TYPE_WORDS[kind]}; got {_short(value)}"
    if kind == "literal_error":
        expected = ctx.get("expected", "")
        return _loc_text(loc), f"must be one of {expected}; got {_short(value)}"
    if kind == "too_short":
        n = ctx.get("min_length")
        return _loc_text(loc), f"needs at least {n} item{'s' if n != 1 else ''}; got {_short(value)}"
    if kind == "too_long":
        n = ctx.get("max_length")
        return _loc_text(loc), f"allows at most {n} item{'s' if n != 1 else ''}; got {_short(value)}"
    if kind == "string_too_short":
        return _loc_text(loc), "must not be empty"
    return _loc_text(loc), f"{err.get('msg', 'invalid value')}; got {_short(value)}"


def _check_keys(data: Any) -> tuple[str, str] | None:
    """The first mapping key that is not a string, as (path, message); recursion-safe."""
    stack: list[tuple[tuple[str | int, ...], Any]] = [((), data)]
    seen: set[int] = set()
    while stack:
        loc, node = stack.pop()
        if id(node) in seen:
            continue
        if isinstance(node, dict):
            seen.add(id(node))
            for k, v in node.items():
                if not isinstance(k, str):
                    return _loc_text(loc) or "(top level)", f"keys must be strings; got key {_short(k)}"
                stack.append((loc + (k,), v))
        elif isinstance(node, list):
            seen.add(id(node))
            stack.extend((loc + (i,), v) for i, v in enumerate(node))
    return None


def validate_study_data(data: Any, source: str = "<study>") -> Study:
    """Validate already-parsed YAML data into a Study, or raise a one-line StudyError."""
    if data is None:
        raise StudyError(f"{source}: the file is empty; expected a study mapping with at least 'name' and 'lambdas'")
    if not isinstance(data, dict):
        kinds: dict[type, str] = {list: "a list", str: "a string"}
        kind = kinds.get(type(data), f"a {type(data).__name__}")
        raise StudyError(f"{source}: the top level must be a mapping (name: ..., top: ..., ...); got {kind}")
    bad_key = _check_keys(data)
    if bad_key:
        raise StudyError(f"{source}: {bad_key[0]}: {bad_key[1]}")
    try:
        return Study.model_validate(data)
    except ValidationError as exc:
        # an unknown key first: a typo ('mas:') is the cause of the "missing" error of the key it meant ('mass')
        errors = sorted(exc.errors(), key=lambda e: e.get("type") != "extra_forbidden")
        path, msg = _error_message(errors[0])
        more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        raise StudyError(f"{source}: {path or '(top level)'}: {msg}{more}") from None
    except RecursionError:
        raise StudyError(f"{source}: the document is nested too deeply") from None


def load_study_text(text: str, source: str = "<string>") -> Study:
    """Parse and validate a study given as YAML text (source names it in messages)."""
    return validate_study_data(parse_yaml(text, source), source)


def read_study_text(path: str | os.PathLike) -> str:
    source = os.fspath(path)
    p = Path(path)
    try:
        if p.is_dir():
            raise StudyError(f"{source}: is a directory; expected a YAML study file")
        if not p.exists():
            raise StudyError(f"{source}: file not found")
        size = p.stat().st_size
        if size > MAX_STUDY_BYTES:
            raise StudyError(f"{source}: file is too large ({size} bytes; a study file is at most 1 MiB)")
        raw = p.read_bytes()
    except StudyError:
        raise
    except OSError as exc:
        raise StudyError(f"{source}: cannot read the file: {exc.strerror or exc}") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise StudyError(f"{source}: not UTF-8 text (bad byte at offset {exc.start})") from None


def load_study(path: str | os.PathLike) -> Study:
    """Read, parse and validate a study file.  Raises StudyError (one line) for any bad input."""
    source = os.fspath(path)
    return load_study_text(read_study_text(path), source)
