"""Reading a user's YAML safely: limits stated, no code evaluated, nothing that can hang.

Every scenario file and ``--set`` value goes through here. The rules, each a one-line
:class:`InputError` naming the file or the field and the limit:

- a scenario file is a regular file (not a FIFO or a device) of at most ``MAX_FILE_BYTES``,
  UTF-8 text without NUL bytes;
- YAML is read by a safe loader (``yaml.SafeLoader``: plain data, no tags that build objects)
  that refuses duplicate keys;
- nesting deeper than ``MAX_DEPTH`` and documents larger than ``MAX_VALUES`` values once YAML
  aliases are expanded (an "alias bomb") are refused before anything walks them;
- every number is finite (NaN and infinities are refused wherever they appear).

Values quoted in error messages are shortened (:func:`short`).
"""

from __future__ import annotations

import math
import os
import reprlib
import stat
from pathlib import Path
from typing import Any

import yaml

from swarm.errors import ConfigError

MAX_FILE_BYTES = 1_000_000
MAX_DEPTH = 64
MAX_VALUES = 1_000_000


class InputError(ConfigError):
    """Bad user input: the message is one line naming the file or field."""


_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = 6
_REPR.maxlevel = 3


def short(value: Any) -> str:
    """repr() of a value cut to a readable length (at most about 80 characters)."""
    text = _REPR.repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def one_line(text: str, limit: int = 400) -> str:
    """A message as one printable line: control characters escaped, at most ``limit`` characters."""
    out = "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))
    return out if len(out) <= limit else out[: limit - 3] + "..."


class UniqueKeyLoader(yaml.SafeLoader):
    """The safe loader, refusing a key given twice in one mapping (YAML would keep the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                continue  # the base class reports unhashable keys
            if key in seen:
                line = key_node.start_mark.line + 1
                raise yaml.constructor.ConstructorError(None, None, f"key {short(key)} is given twice (again on line {line})",
                                                        key_node.start_mark)
            seen[key] = True
        return super().construct_mapping(node, deep=deep)


def _depth_of(node: yaml.Node, limit: int) -> int:
    """Nesting depth of a composed YAML node (iterative: no recursion limit), capped at limit + 1."""
    deepest, stack, seen = 0, [(node, 1)], set()
    while stack:
        n, d = stack.pop()
        if d > limit:
            return d
        deepest = max(deepest, d)
        if id(n) in seen:
            continue
        seen.add(id(n))
        if isinstance(n, yaml.SequenceNode):
            stack.extend((c, d + 1) for c in n.value)
        elif isinstance(n, yaml.MappingNode):
            stack.extend((c, d + 1) for kv in n.value for c in kv)
    return deepest


def _expanded_size(node: yaml.Node, limit: int) -> int:
    """Number of values once aliases are expanded (shared nodes counted each time), capped."""
    memo: dict[int, int] = {}
    order, stack = [], [node]
    while stack:  # post-order without recursion
        n = stack.pop()
        if id(n) in memo:
            continue
        memo[id(n)] = -1
        order.append(n)
        kids = n.value if isinstance(n, yaml.SequenceNode) else [c for kv in n.value for c in kv] if isinstance(n, yaml.MappingNode) else []
        stack.extend(k for k in kids if id(k) not in memo)
    for n in reversed(order):
        kids = n.value if isinstance(n, yaml.SequenceNode) else [c for kv in n.value for c in kv] if isinstance(n, yaml.MappingNode) else []
        memo[id(n)] = min(limit + 1, 1 + sum(memo.get(id(k), 1) for k in kids))
    return memo[id(node)]


def load_yaml_text(text: str, where: str) -> Any:
    """Parse YAML text with the limits above; InputError naming ``where`` (a file, a --set)."""
    if "\x00" in text:
        raise InputError(f"{where}: contains a NUL byte; expected YAML text")
    loader = UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _depth_of(node, MAX_DEPTH) > MAX_DEPTH:
            raise InputError(f"{where}: nested deeper than {MAX_DEPTH} levels")
        if _expanded_size(node, MAX_VALUES) > MAX_VALUES:
            raise InputError(f"{where}: more than {MAX_VALUES:,} values once YAML aliases are expanded")
        return loader.construct_document(node)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        at = f"{where}:{mark.line + 1}:{mark.column + 1}" if mark else where
        raise InputError(f"{at}: invalid YAML: {one_line(e.problem or e.context or '')}") from None
    except yaml.YAMLError as e:
        raise InputError(f"{where}: invalid YAML: {one_line(str(e))}") from None
    except RecursionError:
        raise InputError(f"{where}: nested deeper than {MAX_DEPTH} levels") from None
    except (ValueError, OverflowError) as e:  # a value the constructor cannot build (a 2 MB integer)
        if isinstance(e, InputError):
            raise
        raise InputError(f"{where}: cannot read a value: {one_line(str(e), 120)}") from None
    finally:
        loader.dispose()


def read_yaml_file(path: str | Path) -> Any:
    """Read a scenario file: a regular UTF-8 file of at most MAX_FILE_BYTES, then YAML."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open
    except OSError as e:
        raise InputError(f"{p}: cannot read ({e.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{p}: not a regular file (a scenario is a YAML file)")
        if st.st_size > MAX_FILE_BYTES:
            raise InputError(f"{p}: {st.st_size:,} bytes; a scenario file is at most {MAX_FILE_BYTES:,} bytes")
        data = os.read(fd, MAX_FILE_BYTES + 1)
    except OSError as e:
        raise InputError(f"{p}: cannot read ({e.strerror})") from None
    finally:
        os.close(fd)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"{p}: not UTF-8 text (byte {e.start} is {data[e.start]:#04x})") from None
    return load_yaml_text(text, str(p))


def non_finite(value: Any, path: str = "") -> tuple[str, float] | None:
    """(path, number) of the first NaN or infinite number in a plain-data tree, or None."""
    stack, seen = [(value, path)], set()
    while stack:
        v, at = stack.pop()
        if isinstance(v, float):
            if not math.isfinite(v):
                return at, v
        elif isinstance(v, (dict, list)):
            if id(v) in seen:
                continue
            seen.add(id(v))
            items = v.items() if isinstance(v, dict) else enumerate(v)
            for k, x in reversed(list(items)):
                stack.append((x, f"{at}[{k}]" if isinstance(k, int) else (f"{at}.{k}" if at else str(k))))
    return None
