"""YAML with limits: every file auxhil reads (parameters, scenarios, ``--set`` values, mappings).

``yaml.safe_load`` takes any input: a 5000-deep list ends in a RecursionError,
an alias bomb (a few KB whose aliases expand to billions of nodes) in a
MemoryError as soon as anything walks or prints the data, and a 100 MB file
is parsed before anything looks at it.  Here a document is refused, with one
:class:`~auxhil.errors.ConfigError` line naming the source and the limit,
when

* the file is larger than :data:`MAX_BYTES` (checked from its size, before it is read),
* collections nest deeper than :data:`MAX_DEPTH`,
* it uses more than :data:`MAX_ALIASES` aliases, or
* its nodes, every alias expanded, number more than :data:`MAX_NODES`.

The checks run while the document is composed (before any Python object is
built), in the loader :func:`limited_loader` makes, a :class:`yaml.SafeLoader`: nothing but
plain data is ever constructed.  :func:`quote` gives the short, bounded
``repr`` of a value that error messages use.

PyYAML's pure-Python loader reads the shipped parameter file (~30 KB) in
~40 ms, every start-up of every command, once per file that extends it. A
file's data is therefore kept between processes (:mod:`auxhil.diskcache`,
keyed by the file's bytes, the limits, this module's code and the installed
PyYAML) when JSON gives it back equal: the same types and values, so the
data of a file read again is that of its first read.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import reprlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from auxhil import diskcache
from auxhil.errors import ConfigError
from auxhil.lazyimport import lazy, origin

if TYPE_CHECKING:
    import yaml
    from yaml.nodes import Node
else:
    # executed on the first document parsed: a start-up whose files all come from the store
    # (``load_file``) does not pay PyYAML's import (~40 ms on a slow host, its scanner's regexes)
    yaml = lazy("yaml")

#: largest file read, bytes (the shipped parameter file is ~20 KB, a long scenario a few MB)
MAX_BYTES = 16 * 1024 * 1024
#: deepest nesting of collections (the parameter file nests 4 deep)
MAX_DEPTH = 64
#: most aliases (``*name``) in one document
MAX_ALIASES = 10_000
#: most nodes in one document with every alias expanded
MAX_NODES = 2_000_000

#: files of this many bytes and up (to :data:`CACHE_MAX_BYTES`) keep their data between processes: a smaller
#: one parses in less time than its stored entry takes to read
CACHE_MIN_BYTES = 1024
#: largest file whose data is stored, bytes
CACHE_MAX_BYTES = 4 * 1024 * 1024
#: the stored data's kind in :mod:`auxhil.diskcache`; the loader's code and the installed PyYAML (part of the key)
_DATA_KIND = "yaml-data"
_LOADER = (
    f"{hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]}|"
    f"{origin('yaml')}@{os.stat(origin('yaml')).st_mtime_ns}"
)

#: longest quoted value in an error message, characters
QUOTE_CHARS = 80

_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxstring = QUOTE_CHARS
_REPR.maxother = QUOTE_CHARS
_REPR.maxlong = 40
for _attr in ("maxlist", "maxtuple", "maxdict", "maxset", "maxfrozenset"):
    setattr(_REPR, _attr, 8)


def quote(value: object, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` of at most ``limit`` characters, never expanding a huge or deep value."""
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class YamlLimitError(ConfigError):
    """A document broke one of the limits (re-raised naming the source by :func:`load_text`)."""


@functools.cache
def limited_loader() -> type[yaml.SafeLoader]:
    """``LimitedLoader``: a :class:`yaml.SafeLoader` that counts depth and aliases while it composes.

    Made on first use (PyYAML is executed then, not when this module is imported).
    """

    class LimitedLoader(yaml.SafeLoader):
        def __init__(self, stream: str) -> None:
            super().__init__(stream)
            self._depth = 0
            self._aliases = 0

        def compose_node(self, parent: Node | None, index: int) -> Node | None:
            if self.check_event(yaml.AliasEvent):
                self._aliases += 1
                if self._aliases > MAX_ALIASES:
                    raise YamlLimitError([f"expected at most {MAX_ALIASES} aliases, but got more"])
                return super().compose_node(parent, index)
            self._depth += 1
            if self._depth > MAX_DEPTH:
                raise YamlLimitError([f"expected collections nested at most {MAX_DEPTH} deep, but got deeper"])
            try:
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

    # YAML 1.1 (PyYAML) reads 1e-3, 1E6 and 1.0e308 as strings: a float needs a dot and a signed exponent
    # there. Parameter files and --set values write numbers as YAML 1.2 and JSON do, so those are floats too.
    LimitedLoader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
        list("-+0123456789."),
    )
    return LimitedLoader


def expanded_nodes(root: Node, limit: int = MAX_NODES) -> int:
    """Nodes under ``root`` with every alias expanded (stops counting above ``limit``)."""
    sizes: dict[int, int] = {}
    opened: set[int] = set()  # nodes whose children are being counted
    # iterative post-order walk: a composed document's depth is bounded, but its aliases may share nodes
    stack: list[tuple[Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if key in sizes:
            continue
        children: list[Node] = []
        if isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        if not done:
            if key in opened:  # reached again from below itself: the alias refers to its own ancestor
                raise YamlLimitError(["expected aliases to earlier nodes, but got a recursive alias"])
            opened.add(key)
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in sizes)
            continue
        total = 1
        for c in children:
            size = sizes.get(id(c))
            if size is None:
                raise YamlLimitError(["expected aliases to earlier nodes, but got a recursive alias"])
            total += size
        sizes[key] = min(total, limit + 1)
        opened.discard(key)
    return sizes[id(root)]


def load_text(text: str, source: str) -> Any:
    """Parse one YAML document within the limits; a problem is one ConfigError naming ``source``."""
    if len(text) > MAX_BYTES:
        raise ConfigError([f"{source}: expected at most {MAX_BYTES} characters of YAML, but got {len(text)}"])
    loader = limited_loader()(text)
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        nodes = expanded_nodes(root)
        if nodes > MAX_NODES:
            raise YamlLimitError([f"expected at most {MAX_NODES} nodes with aliases expanded, but got more"])
        return loader.construct_document(root)
    except YamlLimitError as err:
        raise ConfigError([f"{source}: {err}"]) from err
    except yaml.YAMLError as err:
        raise ConfigError([f"{source}: expected valid YAML, but got {_first_line(err)}"]) from err
    finally:
        loader.dispose()


def _first_line(err: yaml.YAMLError) -> str:
    text = " ".join(str(err).split())
    return text if len(text) <= 2 * QUOTE_CHARS else text[: 2 * QUOTE_CHARS - 3] + "..."


def load_file(path: Path) -> Any:
    """Read and parse a YAML file within the limits (its size is checked before it is read)."""
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ConfigError([f"{path}: expected at most {MAX_BYTES} bytes of YAML, but got {size}"])
        with path.open("rb") as fh:
            data = fh.read(MAX_BYTES + 1)  # a file that grows meanwhile is still bounded
    except OSError as err:
        raise ConfigError([f"{path}: expected a readable file, but got {err.strerror or err}"]) from err
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        bad = f"a byte {data[err.start]:#04x} at {err.start}"
        raise ConfigError([f"{path}: expected UTF-8 text, but got {bad}"]) from err
    if not CACHE_MIN_BYTES <= len(data) <= CACHE_MAX_BYTES:
        return load_text(text, str(path))
    key = f"{hashlib.sha256(data).hexdigest()}|{MAX_BYTES},{MAX_DEPTH},{MAX_ALIASES},{MAX_NODES}|{_LOADER}"
    stored = diskcache.load(_DATA_KIND, key)
    if stored is not None:
        return stored
    value = load_text(text, str(path))
    diskcache.save(_DATA_KIND, key, value)
    return value
