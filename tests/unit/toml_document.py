"""Helpers of the fuzzed problem-file test: a small TOML writer and dotted paths into a parsed document."""

from __future__ import annotations

import datetime as dt
import math
import re
from collections.abc import Iterator
from typing import Any

# A path into a parsed TOML document: table keys and array indices.
DocPath = tuple[str | int, ...]

# --------------------------------------------------------------------------------------------
# A small TOML writer (tables, [[jib.sections]], inline tables and arrays, nan/inf, dates)
# --------------------------------------------------------------------------------------------

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _string(s: str) -> str:
    """A TOML basic string: quote, backslash and the control characters escaped."""
    body = "".join(
        f"\\{c}" if c in '"\\' else (f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c) for c in s
    )
    return f'"{body}"'


def _key(name: str) -> str:
    return name if _BARE_KEY.fullmatch(name) else _string(name)


def _value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # 'nan', 'inf', '-inf', '1e+300' are all TOML
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (dt.datetime, dt.date)):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"no TOML for {v!r}")


def _is_table_array(v: object) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def dumps(doc: dict[str, Any]) -> str:
    """TOML text of `doc`: top-level tables as [headers], arrays of tables as [[headers]], the rest inline."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for name, table in doc.items():
        if not isinstance(table, dict):
            continue
        lines.append(f"\n[{_key(name)}]")
        lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items() if not _is_table_array(v)]
        for k, items in table.items():
            if _is_table_array(items):
                for item in items:
                    lines.append(f"\n[[{_key(name)}.{_key(k)}]]")
                    lines += [f"{_key(kk)} = {_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


def comparable(v: object) -> object:
    """`v` with NaN replaced by a marker, so that parsed documents compare with ==."""
    if isinstance(v, dict):
        return {k: comparable(x) for k, x in v.items()}
    if isinstance(v, list):
        return [comparable(x) for x in v]
    if isinstance(v, float) and math.isnan(v):
        return "<nan>"
    return v


# --------------------------------------------------------------------------------------------
# Paths in the document
# --------------------------------------------------------------------------------------------


def walk(node: object, path: DocPath = ()) -> Iterator[tuple[DocPath, object]]:
    if path:
        yield path, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from walk(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from walk(v, (*path, i))


def dotted(path: DocPath) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def parse_dotted(key: str) -> DocPath | None:
    parts: list[str | int] = []
    for m in re.finditer(r"(?:^|\.)([^.\[\]]+)|\[(\d+)\]", key):
        parts.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
    return tuple(parts) if dotted(tuple(parts)) == key else None


def get_path(doc: object, path: DocPath) -> object:
    for part in path:
        doc = doc[part]  # type: ignore[index]
    return doc


def resolves(doc: object, key: str) -> bool:
    """Whether the dotted key (``jib.sections[1].I_y``) names a value in `doc`."""
    path = parse_dotted(key)
    if not path:
        return False
    try:
        get_path(doc, path)
    except (KeyError, IndexError, TypeError):
        return False
    return True


def norm_key(key: str) -> str:
    return re.sub(r"\[\d+\]", "[]", key)
