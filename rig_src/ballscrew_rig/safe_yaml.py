"""Reading YAML that a user wrote: bounded, no object construction, no duplicate keys.

Every problem raises :class:`UserInputError` with one message that names the file, the key or
line, the value and what is allowed. Callers turn it into exit code 2.

Numbers are read as YAML 1.2 (core schema) writes them, not as PyYAML's YAML 1.1: ``1e-3`` and
``2.1e-8`` are numbers (1.1 reads them as text), ``3_0_0``, ``0x1f``, ``010`` (octal 8 in 1.1) and
``1:30`` (90 in 1.1) are text, which a number key then refuses. Control characters (raw or as an
escape such as ``"\0"``) are refused in every value: they end up in paths and folder names.
"""
from __future__ import annotations

import errno
import math
import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml

MAX_FILE_BYTES = 2_000_000
"""Largest YAML file accepted [bytes]; scenario and rig files are a few kB."""
MAX_DEPTH = 32
"""Deepest nesting of mappings and sequences accepted."""
MAX_NODES = 200_000
"""Most YAML nodes accepted (bounds alias expansion, 'billion laughs')."""


_CONTROL_CHARACTER = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")
"""C0 and C1 control characters and DEL; tab, newline and carriage return are text."""
_NOT_ON_ONE_LINE = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")


class UserInputError(ValueError):
    """A mistake in a file or argument a user gave: one clear message, exit code 2.

    The message is kept on one line: a newline or control character that came with the user's
    input (a key, a file name) is shown escaped (``\\n``, ``\\x07``)."""

    def __init__(self, message: object = "") -> None:
        text = str(message)
        super().__init__(_NOT_ON_ONE_LINE.sub(lambda m: repr(m.group())[1:-1], text))
_INT_TAG, _FLOAT_TAG = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
_YAML12_INT = re.compile(r"^[-+]?[0-9]+$")
_YAML12_FLOAT = re.compile(r"""^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
                              |[-+]?[0-9]+[eE][-+]?[0-9]+
                              |[-+]?\.(?:inf|Inf|INF)
                              |\.(?:nan|NaN|NAN))$""", re.VERBOSE)


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys and bounds depth and size of the document."""

    def __init__(self, stream: str, path: str) -> None:
        super().__init__(stream)
        self._path = path
        self._nodes = 0

    def construct_document(self, node: yaml.Node) -> Any:
        self._check_tree(node, 0, set())
        return super().construct_document(node)

    def _check_tree(self, node: yaml.Node, depth: int, seen: set[int], key: str = "") -> None:
        if isinstance(node, yaml.ScalarNode) and isinstance(node.value, str):
            bad = _CONTROL_CHARACTER.search(node.value)
            if bad:
                raise UserInputError(
                    f"{self._path}: line {node.start_mark.line + 1}: key '{key or '<top level>'}' has value "
                    f"{_short(node.value)} with the control character U+{ord(bad.group()):04X}; allowed: printable "
                    "text (tab and newline are fine)")
        if depth > MAX_DEPTH:
            raise UserInputError(
                f"{self._path}: line {node.start_mark.line + 1}: nesting deeper than {MAX_DEPTH} levels; "
                "allowed: at most 32 levels of mappings and lists")
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise UserInputError(
                f"{self._path}: more than {MAX_NODES} YAML nodes (aliases expanded); allowed: a scenario-sized file")
        path = key
        if isinstance(node, yaml.MappingNode):
            keys: dict[Any, int] = {}
            for key_node, value_node in node.value:
                key = key_node.value if isinstance(key_node, yaml.ScalarNode) else repr(key_node)
                if key in keys:
                    raise UserInputError(
                        f"{self._path}: line {key_node.start_mark.line + 1}: duplicate key '{key}' "
                        f"(first on line {keys[key]}); allowed: each key once per mapping")
                keys[key] = key_node.start_mark.line + 1
                here = f"{path}.{key}" if path else str(key)
                self._check_tree(key_node, depth + 1, seen, here)
                self._check_tree(value_node, depth + 1, seen, here)
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                self._check_tree(item, depth + 1, seen, f"{path}[{i}]")


def _refuse_tag(loader: yaml.SafeLoader, tag_suffix: str, node: yaml.Node) -> Any:
    raise UserInputError(
        f"{getattr(loader, '_path', '<yaml>')}: line {node.start_mark.line + 1}: YAML tag '!{tag_suffix}' is not "
        "allowed; allowed: plain YAML values (numbers, strings, lists, mappings)")


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    return int(loader.construct_scalar(node), 10)


def _construct_float(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> float:
    text = str(loader.construct_scalar(node)).lower()
    if text.endswith((".inf", ".nan")):
        return -math.inf if text.startswith("-") else (math.nan if text.endswith("nan") else math.inf)
    return float(text)


_StrictLoader.add_multi_constructor("!", _refuse_tag)
_StrictLoader.add_multi_constructor("tag:yaml.org,2002:python/", _refuse_tag)
# YAML 1.2 core numbers (module docstring) instead of PyYAML's YAML 1.1 resolvers.
_StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in (_INT_TAG, _FLOAT_TAG)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_StrictLoader.add_implicit_resolver(_INT_TAG, _YAML12_INT, list("-+0123456789"))
_StrictLoader.add_implicit_resolver(_FLOAT_TAG, _YAML12_FLOAT, list("-+.0123456789"))
_StrictLoader.add_constructor(_INT_TAG, _construct_int)
_StrictLoader.add_constructor(_FLOAT_TAG, _construct_float)


def check_input_path(path: Path, what: str, allowed: str = "a path to an existing, readable YAML file") -> None:
    """``path`` is a readable regular file, else one message ``<what> file '<path>' <what is wrong>;
    allowed: <allowed>``.

    Raises
    ------
    UserInputError
        It does not exist, is a directory, a symlink loop, not a regular file (a FIFO would block),
        cannot be read, or its name holds a NUL character.
    """
    allowed = f"allowed: {allowed}"
    try:
        mode = os.stat(path).st_mode
    except ValueError:  # an embedded NUL byte
        raise UserInputError(f"{what} file {_short(str(path))}: the path holds a NUL character; {allowed}") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            reason = "is a symlink loop"
        elif exc.errno in (errno.ENOENT, errno.ENOTDIR):
            reason = "does not exist"
        else:
            reason = f"cannot be opened ({exc.strerror})"
        raise UserInputError(f"{what} file '{path}' {reason}; {allowed}") from None
    if stat.S_ISDIR(mode):
        raise UserInputError(f"{what} file '{path}' is a directory; {allowed} (not a folder)")
    if not stat.S_ISREG(mode):
        raise UserInputError(f"{what} file '{path}' is not a regular file (a device, FIFO or socket); {allowed}")
    if not os.access(path, os.R_OK):
        raise UserInputError(f"{what} file '{path}' cannot be read (permission denied); {allowed}")


def load_yaml_mapping(path: Path | str, what: str = "file") -> dict[str, Any]:
    """Load a YAML file that must hold one mapping at the top.

    Parameters
    ----------
    path
        The file.
    what
        What the file is, for messages ("scenario", "rig").

    Returns
    -------
    dict
        The top-level mapping.

    Raises
    ------
    UserInputError
        Missing, too large, empty, not YAML, not a mapping, duplicate keys, tags, too deep.
    """
    p = Path(path)
    check_input_path(p, what)
    data = _parse(_read_text(p, what), f"{what} file '{p}'")
    if data is None:
        raise UserInputError(f"{what} file '{p}' is empty; allowed: a YAML mapping of keys to values")
    if not isinstance(data, dict):
        raise UserInputError(
            f"{what} file '{p}': the top level is a {type(data).__name__} ({_short(data)}); "
            "allowed: a mapping of keys to values")
    return data


def _read_text(p: Path, what: str) -> str:
    """The file's text: at most :data:`MAX_FILE_BYTES` of UTF-8, not blank (else UserInputError)."""
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise UserInputError(
            f"{what} file '{p}' is {size} bytes; allowed: at most {MAX_FILE_BYTES} bytes")
    try:
        with p.open("rb") as fh:  # bounded even if the file grew since stat
            text = fh.read(MAX_FILE_BYTES + 1).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UserInputError(f"{what} file '{p}' is not UTF-8 text ({exc.reason}); allowed: a UTF-8 YAML file") from None
    except OSError as exc:
        raise UserInputError(f"{what} file '{p}' cannot be read ({exc.strerror}); allowed: a readable YAML "
                             "file") from None
    if len(text) > MAX_FILE_BYTES:
        raise UserInputError(f"{what} file '{p}' is larger than {MAX_FILE_BYTES} bytes; allowed: at most "
                             f"{MAX_FILE_BYTES} bytes")
    if not text.strip():
        raise UserInputError(f"{what} file '{p}' is empty; allowed: a YAML mapping of keys to values")
    return text


def _parse(text: str, where: str) -> Any:
    """The one YAML document of ``text`` (``where``: the file, for messages), read by the strict loader."""
    loader = None
    try:
        loader = _StrictLoader(text, where)  # the reader refuses raw control characters here
        return loader.get_single_data()
    except UserInputError:
        raise
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        column = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        raise UserInputError(
            f"{where}: line {line}, column {column}: the control character U+{exc.character:04X} "
            "is not allowed; allowed: printable UTF-8 text (tab and newline are fine)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise UserInputError(f"{where}: {at}not valid YAML ({problem}); allowed: a YAML mapping") from None
    except RecursionError:
        raise UserInputError(f"{where}: nesting too deep; allowed: at most {MAX_DEPTH} levels") from None
    finally:
        if loader is not None:
            loader.dispose()


def plain(value: Any) -> Any:
    """``value`` with NumPy scalars and arrays (also inside lists and dicts) as Python numbers and
    lists, so that messages read ``144.0``, not ``np.float64(144.0)``."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, dict):
        return {plain(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value] if isinstance(value, list) else tuple(plain(v) for v in value)
    return value


def _short(value: Any, limit: int = 60) -> str:
    text = repr(plain(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."
