"""Input files: the one YAML reader of vehicle and study files, and bounded error text.

:func:`load_file` reads a file (a regular file or a pipe, at most :data:`MAX_BYTES`) and
parses it with one set of rules for every file the project reads:

* the YAML core types only (mappings, sequences, text, numbers, booleans, null); a date
  is text, and any other tag (``!!binary``, ``!!set``, ``!!python/...``) is refused;
* numbers as a person writes them: ``1e3``, ``1E-3`` and ``.5e3`` are floats, as in YAML
  1.2 (YAML 1.1 reads them as text);
* a key given twice in one mapping is refused, naming the key and both lines (a key
  from a ``<<`` merge is overridden by the mapping's own, as YAML says);
* mapping keys are text, numbers or booleans;
* bounded work and memory: at most :data:`MAX_NODES` values, nested at most
  :data:`MAX_DEPTH` deep, and aliases that repeat at most :data:`MAX_ALIAS_NODES` values
  and :data:`MAX_ALIAS_TEXT` characters in all (an alias "bomb" is refused at its line);
  a recursive alias is refused.

The result keeps the line of every mapping key and sequence item (:class:`Parsed`), so an
error about an entry can name its line. Every problem is an :class:`InputError` naming
the file and, when there is one, the line; callers turn it into their own error type.

:func:`quote` and :func:`one_line` keep error text bounded: a value in a message is
shortened to :data:`QUOTE_LIMIT` characters, and a message is one line of at most
:data:`MESSAGE_LIMIT` characters.
"""
from __future__ import annotations

import math
import os
import re
import reprlib
import stat
from pathlib import Path
from typing import Any

import yaml

from petrel_mj.errors import PetrelError

#: bytes: the largest input file (vehicle and study files are a few kB)
MAX_BYTES = 1 << 20
#: values (scalars, mappings, sequences) in one file, aliases expanded
MAX_NODES = 20_000
#: nesting of mappings and sequences, aliases expanded
MAX_DEPTH = 64
#: values repeated through aliases, in all
MAX_ALIAS_NODES = 10_000
#: characters of text repeated through aliases, in all
MAX_ALIAS_TEXT = MAX_BYTES
#: characters: the longest value quoted in an error message
QUOTE_LIMIT = 80
#: characters: the longest error message
MESSAGE_LIMIT = 2000

_MAP = "tag:yaml.org,2002:map"
_SEQ = "tag:yaml.org,2002:seq"
_STR = "tag:yaml.org,2002:str"
_MERGE = "tag:yaml.org,2002:merge"
_SCALAR_TAGS = {_STR, "tag:yaml.org,2002:int", "tag:yaml.org,2002:float", "tag:yaml.org,2002:bool",
                "tag:yaml.org,2002:null"}


class InputError(PetrelError, ValueError):
    """An input file cannot be read or parsed; names the file and, if known, the line."""

    def __init__(self, reason: str, source: str, line: int | None = None):
        self.reason, self.source, self.line = one_line(reason), str(source), line
        where = f"{self.source}, line {line}" if line is not None else self.source
        super().__init__(one_line(f"{where}: {self.reason}"))


# ------------------------------------------------------------------------- error text
class _Repr(reprlib.Repr):
    def __init__(self):
        super().__init__()
        self.maxstring = self.maxother = self.maxlong = QUOTE_LIMIT
        self.maxlevel, self.maxlist, self.maxtuple, self.maxdict = 3, 6, 6, 4

    def repr_int(self, x, level):
        if abs(x).bit_length() > 256:  # past 77 digits (repr fails past 4300)
            return f"<an integer of about {int(abs(x).bit_length() * 0.30103) + 1} digits>"
        return super().repr_int(x, level)


_REPR = _Repr()


def quote(value: Any, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` for an error message: one line, at most ``limit`` characters."""
    try:
        text = _REPR.repr(value)
    except Exception:  # noqa: BLE001 (a value whose repr fails is still named)
        text = f"<{type(value).__name__}>"
    text = one_line(text)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def number(x) -> str:
    """A number for an error message: as short as ``:g`` when that shows it exactly, else
    every digit (``repr``), so that a value just outside a range is not shown as its end."""
    x = float(x)
    short = f"{x:g}"
    return short if not math.isfinite(x) or float(short) == x else repr(x)


def one_line(text: str, limit: int = MESSAGE_LIMIT) -> str:
    """``text`` with its line breaks written as ``\\n``, shortened to ``limit`` characters."""
    text = str(text).replace("\r\n", "\\n").replace("\n", "\\n").replace("\r", "\\r")
    return text if len(text) <= limit else text[:limit - 3] + "..."


# ---------------------------------------------------------------------------- reading
def read_text(path: str | Path, what: str = "file") -> str:
    """The text of ``path`` (UTF-8), read up to :data:`MAX_BYTES`; ``what`` names it in errors.

    A regular file or a pipe is read; a directory or a device (``/dev/zero``) is refused
    before reading.
    """
    name = str(path)
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read {what}: {getattr(exc, 'strerror', None) or exc}", name) from None
    if stat.S_ISDIR(mode):
        raise InputError(f"cannot read {what}: it is a directory", name)
    if not (stat.S_ISREG(mode) or stat.S_ISFIFO(mode)):  # a pipe: read up to MAX_BYTES too
        kind = "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else \
            "a socket" if stat.S_ISSOCK(mode) else "a special file"
        raise InputError(f"cannot read {what}: it is {kind}, not a regular file", name)
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_BYTES + 1)
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror or exc}", name) from None
    if len(data) > MAX_BYTES:
        raise InputError(f"{what} is larger than {_size(MAX_BYTES)}; refusing to read it", name)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(f"not a UTF-8 text file ({exc.reason} at byte {exc.start})", name, line) from None


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n % (1 << 20) == 0 else f"{n >> 10} KiB" if n % 1024 == 0 else f"{n} bytes"


def load_file(path: str | Path, what: str = "file") -> "Parsed":
    """Read and parse ``path`` (see the module docstring)."""
    return parse(read_text(path, what), str(path))


# ---------------------------------------------------------------------------- parsing
_FLOAT_WITHOUT_DOT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class Loader(yaml.SafeLoader):
    """SafeLoader whose composer stops at :data:`MAX_NODES` values and :data:`MAX_DEPTH`
    levels (before Python's recursion limit), with the resolvers of the module docstring."""

    yaml_implicit_resolvers = {
        first: [(tag, regex) for tag, regex in resolvers
                if tag not in ("tag:yaml.org,2002:timestamp", "tag:yaml.org,2002:value",
                               "tag:yaml.org,2002:yaml")]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def __init__(self, text, source="<text>"):
        super().__init__(text)
        self.source, self.depth, self.nodes = source, 0, 0

    def compose_node(self, parent, index):
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise InputError(f"more than {MAX_NODES} values in one file", self.source,
                             self.peek_event().start_mark.line + 1)
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                raise InputError(f"nested deeper than {MAX_DEPTH} levels", self.source,
                                 self.peek_event().start_mark.line + 1)
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_WITHOUT_DOT, list("-+.0123456789"))


class Parsed:
    """A parsed file: ``data`` and the line of every mapping key and sequence item."""

    def __init__(self, data, lines: dict, source: str):
        self.data, self.lines, self.source = data, lines, source

    def line(self, path) -> int | None:
        """The line of the entry at key path ``path``, or of its nearest parent with one."""
        path = tuple(path)
        while path and path not in self.lines:
            path = path[:-1]
        return self.lines.get(path)


def parse(text: str, source: str = "<text>") -> Parsed:
    """Parse one YAML document (see the module docstring); raises :class:`InputError`."""
    source = str(source)
    loader = None
    try:
        try:
            loader = Loader(text, source)  # its reader refuses control characters at once
            node = loader.get_single_node()
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            problem = exc.problem or exc.context or type(exc).__name__
            if exc.context and exc.problem and not exc.context.startswith("while"):
                problem = f"{exc.context}, {exc.problem}"  # e.g. a second document
            raise InputError(f"not valid YAML: {problem}", source, mark.line + 1 if mark else None) from None
        except yaml.reader.ReaderError as exc:
            line = text.count("\n", 0, exc.position) + 1 if isinstance(exc.position, int) else None
            what = f"character #x{exc.character:04x}" if isinstance(exc.character, int) else "character"
            raise InputError(f"not valid YAML: unacceptable {what} ({exc.reason})", source, line) from None
        except yaml.YAMLError as exc:
            raise InputError(f"not valid YAML: {exc}", source) from None
        builder = _Builder(loader, source)
        data = builder.build(node, (), 0, False) if node is not None else None
        return Parsed(data, builder.lines, source)
    finally:
        if loader is not None:
            loader.dispose()


class _Builder:
    """Python values from the composed nodes: every alias expanded, counted and bounded."""

    def __init__(self, loader: Loader, source: str):
        self.loader, self.source = loader, source
        self.lines: dict[tuple, int] = {}
        self.seen: set[int] = set()  # nodes built once: a second visit is through an alias
        self.open: set[int] = set()  # nodes being built: a visit here is a recursive alias
        self.nodes = self.alias_nodes = self.alias_text = 0

    def fail(self, node, reason):
        raise InputError(reason, self.source, node.start_mark.line + 1)

    def count(self, node, depth, via_alias, line):
        """Count ``node`` (at ``line`` of the file); whether it is reached through an alias."""
        if depth > MAX_DEPTH:
            raise InputError(f"nested deeper than {MAX_DEPTH} levels (aliases expanded)", self.source, line)
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise InputError(f"more than {MAX_NODES} values (aliases expanded)", self.source, line)
        key = id(node)
        via_alias = via_alias or key in self.seen
        self.seen.add(key)
        if via_alias:
            self.alias_nodes += 1
            if isinstance(node, yaml.ScalarNode):
                self.alias_text += len(node.value)
            if self.alias_nodes > MAX_ALIAS_NODES or self.alias_text > MAX_ALIAS_TEXT:
                raise InputError(f"aliases repeat more than {MAX_ALIAS_NODES} values or "
                                 f"{_size(MAX_ALIAS_TEXT)} of text in all (an alias bomb?)",
                                 self.source, line)
        return via_alias

    def build(self, node, path, depth, via_alias):
        line = self.lines.setdefault(path, node.start_mark.line + 1)  # where it is used
        via_alias = self.count(node, depth, via_alias, line)
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node)
        key = id(node)
        if key in self.open:
            self.fail(node, "recursive alias: a node contains itself")
        self.open.add(key)
        try:
            if isinstance(node, yaml.SequenceNode):
                if node.tag != _SEQ:
                    self.fail(node, f"unsupported tag {quote(node.tag)} (plain YAML only)")
                out = []
                for i, item in enumerate(node.value):  # an alias item: the list's line
                    self.lines[path + (i,)] = line if id(item) in self.seen else item.start_mark.line + 1
                    out.append(self.build(item, path + (i,), depth + 1, via_alias))
                return out
            if node.tag != _MAP:
                self.fail(node, f"unsupported tag {quote(node.tag)} (plain YAML only)")
            return self.mapping(node, path, depth, via_alias)
        finally:
            self.open.discard(key)

    def scalar(self, node):
        tag = node.tag
        if tag == _MERGE:  # '<<' where no merge can be: text
            return node.value
        if tag not in _SCALAR_TAGS:
            self.fail(node, f"unsupported tag {quote(tag)} (plain YAML only)")
        try:
            return self.loader.construct_object(node)
        except (yaml.YAMLError, ValueError, OverflowError) as exc:
            problem = getattr(exc, "problem", None) or str(exc)
            if "digits" in problem:  # Python's limit on the length of an integer
                problem = f"an integer of {len(node.value)} digits is too long"
            self.fail(node, f"bad value {quote(node.value)}: {problem}")

    def mapping(self, node, path, depth, via_alias):
        out: dict = {}
        pairs = [(k, v) for k, v in node.value if not (isinstance(k, yaml.ScalarNode) and k.tag == _MERGE)]
        for knode, vnode in node.value:  # merges first: the mapping's own keys override them
            if isinstance(knode, yaml.ScalarNode) and knode.tag == _MERGE:
                self.count(knode, depth + 1, via_alias, knode.start_mark.line + 1)
                self.merge(vnode, path, depth, via_alias, out)
        own: dict = {}
        for knode, vnode in pairs:
            if not isinstance(knode, yaml.ScalarNode):
                kind = "a mapping" if isinstance(knode, yaml.MappingNode) else "a list"
                self.fail(knode, f"mapping keys must be text, numbers or booleans, not {kind}")
            self.count(knode, depth + 1, via_alias, knode.start_mark.line + 1)
            key = self.scalar(knode)
            line = knode.start_mark.line + 1
            if key is None or not isinstance(key, (str, int, float, bool)):
                self.fail(knode, f"mapping keys must be text, numbers or booleans, got {quote(key)}")
            if key in own:
                self.fail(knode, f"duplicate key {quote(key)} (first at line {own[key]}; a key may "
                                 "appear once in a mapping)")
            own[key] = line
            sub = path + (key,)
            self.lines[sub] = line
            out.pop(key, None)
            out[key] = self.build(vnode, sub, depth + 1, via_alias)
        return out

    def merge(self, vnode, path, depth, via_alias, out):
        """``<<: *anchor`` or ``<<: [*a, *b]``: of the merged mappings the earlier wins."""
        sources = [vnode]
        if isinstance(vnode, yaml.SequenceNode):
            self.count(vnode, depth + 1, via_alias, vnode.start_mark.line + 1)
            sources = vnode.value
        for sub in sources:
            if not isinstance(sub, yaml.MappingNode):
                self.fail(sub, "a merge key '<<' needs a mapping or a list of mappings")
            value = self.build(sub, path, depth, via_alias)  # its keys keep their own lines
            for key, item in value.items():
                out.setdefault(key, item)
