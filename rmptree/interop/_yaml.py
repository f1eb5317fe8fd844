"""Reading and writing the values of Isaac Sim / Lula YAML files, with errors that name the file and the key."""

from __future__ import annotations

import json
import math
import os
import re
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError


class IsaacConfigWarning(UserWarning):
    """An Isaac / Lula file has keys rmptree does not know (they are skipped and listed on ``ignored``)."""


class Ignored(NamedTuple):
    """A key of an Isaac file that the import does not use: ``key`` its dotted path in the file
    (e.g. ``rmp_params.collision_rmp.damping_robustness_eps``), ``reason`` why."""

    key: str
    reason: str


# --- reading YAML ---------------------------------------------------------------------------------------


def read_document(source, what: str, error: type[ConfigError] = ConfigError) -> tuple[dict, str]:
    """(the file's top-level mapping, a label naming the file for messages) from a path, YAML text or a dict;
    a problem raises ``error`` (a ConfigError). A string without a newline that names an existing file, or
    ends in ``.yaml``/``.yml``, is a path; any other string is YAML text. Uses libyaml's parser when PyYAML
    has it (about ten times faster than the pure-Python one on MotionBenchMaker's 1400 files)."""
    if isinstance(source, dict):
        return source, f"<{what}>"
    path = None
    if isinstance(source, os.PathLike):
        path = Path(source)
    elif isinstance(source, str) and "\n" not in source:
        try:
            is_file = Path(source).is_file()
        except (OSError, ValueError):  # too long, or a NUL: not a file name
            is_file = False
        if is_file or source.strip().endswith((".yaml", ".yml")):
            path = Path(source)
    if path is not None:
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise error(f"{path}: cannot read the {what}: {exc}") from exc
        label = str(path)
    elif isinstance(source, str):
        text, label = source, f"<{what} text>"
    else:
        raise error(f"{what}: expected a file path, YAML text or a dict, got {type(source).__name__}")
    import yaml  # imported here: only the YAML readers need it

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        doc = yaml.load(text, Loader=loader)  # noqa: S506 (a safe loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise error(f"{label}: not valid YAML{where}: {problem}") from None
    except Exception as exc:  # a YAML bomb or a recursion limit: still the library's error
        raise error(f"{label}: cannot parse the YAML: {type(exc).__name__}: {exc}") from None
    if doc is None:
        raise error(f"{label}: the {what} is empty")
    if not isinstance(doc, dict):
        hint = " (nor is it a file that exists)" if path is None and isinstance(doc, str) else ""
        raise error(
            f"{label}: expected a mapping of keys at the top of the {what}, got {describe(doc)}{hint}"
        )
    return doc, label


def describe(value) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "nothing (null)"
    return f"{type(value).__name__} {value!r}"


def as_mapping(value, key: str, label: str) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(f"{label}: '{key}' must be a mapping of keys, got {describe(value)}")
    return value


def as_list(value, key: str, label: str) -> list:
    if not isinstance(value, list):
        raise ConfigError(f"{label}: '{key}' must be a list, got {describe(value)}")
    return value


def as_number(value, key: str, label: str) -> float:
    """A finite number; a string that spells one is read as it (Isaac's parser reads ``1e-3`` as a number)."""
    v = None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        v = float(value)
    elif isinstance(value, str):
        try:
            v = float(value.strip())
        except ValueError:
            v = None
    if v is None:
        raise ConfigError(f"{label}: '{key}' must be a number, got {describe(value)}")
    if not math.isfinite(v):
        raise ConfigError(f"{label}: '{key}' must be finite, got {value!r}")
    return v


def as_numbers(value, key: str, label: str, length: int | None = None) -> np.ndarray:
    items = as_list(value, key, label)
    out = np.array([as_number(v, f"{key}[{i}]", label) for i, v in enumerate(items)], dtype=float)
    if length is not None and out.shape[0] != length:
        raise ConfigError(
            f"{label}: '{key}' must have {length} values (one per c-space joint), got {len(items)}"
        )
    return out


def as_name(value, key: str, label: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{label}: '{key}' must be a name (a non-empty string), got {describe(value)}")
    return value


def warn_unknown(ignored: list[Ignored], label: str) -> None:
    unknown = [i.key for i in ignored if i.reason.startswith("unknown")]
    if unknown:
        warnings.warn(
            f"{label}: skipped key(s) rmptree does not know: {', '.join(unknown)} (listed on .ignored)",
            IsaacConfigWarning,
            stacklevel=3,
        )


# --- writing YAML ---------------------------------------------------------------------------------------


def yaml_float(v: float) -> str:
    """A float as YAML that PyYAML and Isaac's parser both read back exactly (``1e-05`` → ``1.0e-05``)."""
    s = repr(float(v) + 0.0)
    if "e" in s and "." not in s.split("e")[0]:
        mantissa, exponent = s.split("e")
        s = f"{mantissa}.0e{exponent}"
    return s


def yaml_floats(values) -> str:
    return "[" + ", ".join(yaml_float(v) for v in values) + "]"


_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_./-]*")
_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}


def yaml_name(name: str) -> str:
    """A name as a YAML scalar: plain when that reads back as the same string, else double-quoted."""
    name = str(name)
    if _PLAIN.fullmatch(name) and name.lower() not in _YAML_WORDS:
        return name
    return json.dumps(name)
