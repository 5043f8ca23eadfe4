"""docs/configuration.md generated from conf/: every config group with its options, every key
of every config file with its default and the comment written beside it, and every field of the
settings dataclasses those files build on (`rndf.config_store.SCHEMAS`).

    text = configuration_markdown(Path("conf"))    # what `python -m pipelines.report` writes

YAML values are read with PyYAML (interpolations such as `${task.name}` shown as written),
comments from the line of the key (or the comment lines just above it); a dataclass field's
default and comment come from its class, the same way.
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
import re
import typing
from pathlib import Path

import yaml

_KEY = re.compile(r"^(?P<indent>\s*)(?P<key>[A-Za-z_][\w-]*)\s*:(?P<rest>.*)$")


def _comment(rest: str) -> str:
    """The comment after a YAML value on its line ('' when none), outside quotes."""
    quote = None
    for i, ch in enumerate(rest):
        if ch in "\"'" and quote in (None, ch):
            quote = None if quote == ch else ch
        elif ch == "#" and quote is None and (i == 0 or rest[i - 1].isspace()):
            return rest[i + 1:].strip()
    return ""


def key_comments(text: str) -> dict[str, str]:
    """Dotted key path -> its comment (the line's own, else the comment block right above it)."""
    out: dict[str, str] = {}
    stack: list[tuple[int, str]] = []
    above: list[str] = []
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped:
            above = []
            continue
        if stripped.startswith("#"):
            above.append(stripped.lstrip("#").strip())
            continue
        m = _KEY.match(line)
        if not m:
            above = []
            continue
        indent = len(m["indent"])
        while stack and stack[-1][0] >= indent:
            stack.pop()
        path = ".".join([k for _, k in stack] + [m["key"]])
        stack.append((indent, m["key"]))
        note = _comment(m["rest"]) or " ".join(a for a in above if a)
        if note:
            out[path] = note
        above = []
    return out


def _fmt(value) -> str:
    if isinstance(value, (dict, list)):
        text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    else:
        text = "null" if value is None else str(value).lower() if isinstance(value, bool) else str(value)
    return "`" + text.replace("|", "\\|") + "`"


def _rows(data: dict, comments: dict[str, str], prefix: str = "") -> list[str]:
    rows = []
    for key, value in data.items():
        path = f"{prefix}{key}"
        if key == "defaults" and not prefix:
            continue
        note = comments.get(path, "").replace("|", "\\|")
        if isinstance(value, dict) and value and not _flow_line(comments, path, value):
            if note:
                rows.append(f"| `{path}` | | {note} |")
            rows += _rows(value, comments, path + ".")
        else:
            rows.append(f"| `{path}` | {_fmt(value)} | {note} |")
    return rows


def _flow_line(comments: dict[str, str], path: str, value: dict) -> bool:
    """A mapping written on one line (`{a: 1, b: 2}`) is shown as one value."""
    return not any(k.startswith(path + ".") for k in comments) and len(yaml.safe_dump(value)) < 120


def _defaults(data: dict) -> str:
    items = []
    for d in data.get("defaults") or []:
        items.append(d if isinstance(d, str) else ", ".join(f"{k}: {v}" for k, v in d.items()))
    return ", ".join(f"`{i}`" for i in items)


def _file_section(path: Path, title: str) -> list[str]:
    text = path.read_text()
    data = yaml.safe_load(text) or {}
    head = [line.lstrip("#").strip() for line in text.splitlines()[:3] if line.startswith("#")]
    lines = [f"### {title}", ""]
    if head:
        lines += [" ".join(h for h in head if h and not h.startswith("@package")), ""]
    if data.get("defaults"):
        lines += [f"Defaults list: {_defaults(data)}.", ""]
    rows = _rows(data, key_comments(text))
    if rows:
        lines += ["| key | default | what it is |", "|---|---|---|", *rows, ""]
    return lines


def _field_default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default.value if isinstance(f.default, enum.Enum) else f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return "???"


def _choices(hint) -> list[str]:
    for arg in (hint, *typing.get_args(hint)):
        if isinstance(arg, type) and issubclass(arg, enum.Enum):
            return [m.value for m in arg]
    return []


def schema_section(name: str, cls: type) -> list[str]:
    """The rows of one settings dataclass: field, default, what it is (its comment; choices of an enum)."""
    comments = {}
    for base in reversed([c for c in cls.__mro__ if dataclasses.is_dataclass(c)]):   # inherited fields too
        comments.update(key_comments(inspect.getsource(base).split("\n", 1)[1]))   # the body, one indent level
    hints = typing.get_type_hints(cls)
    doc = " ".join((cls.__doc__ or "").split()) if cls.__doc__ and not cls.__doc__.startswith(cls.__name__ + "(") else ""
    lines = [f"### `schema/{name}`: `{cls.__module__}.{cls.__name__}`", ""]
    if doc:
        lines += [doc, ""]
    lines += ["| key | default | what it is |", "|---|---|---|"]
    for f in dataclasses.fields(cls):
        note = comments.get(f.name, "")
        choices = _choices(hints[f.name])
        if choices:
            note = (note + "; " if note else "") + "one of " + ", ".join(choices)
        lines.append(f"| `{f.name}` | {_fmt(_field_default(f))} | {note.replace('|', chr(92) + '|')} |")
    return lines + [""]


def configuration_markdown(conf: Path) -> str:
    conf = Path(conf)
    lines = ["# Configuration", "",
             "Generated from `conf/` by `python -m pipelines.report`; do not edit. Every stage is a Hydra app: "
             "`python -m pipelines.<stage> key=value group=option`. A stage's config is its file in `conf/` "
             "(first section); groups choose a file of their folder (second section).", "",
             "## Stage configs", ""]
    for path in sorted(conf.glob("*.yaml")):
        lines += _file_section(path, f"`conf/{path.name}`")
    lines += ["## Config groups", ""]
    groups = sorted({p.parent for p in conf.rglob("*.yaml") if p.parent != conf})
    for group in groups:
        name = group.relative_to(conf).as_posix()
        options = sorted(p.stem for p in group.glob("*.yaml"))
        lines += [f"### Group `{name}`", "", "Options: " + ", ".join(f"`{o}`" for o in options) + ".", ""]
        for path in sorted(group.glob("*.yaml")):
            lines += _file_section(path, f"`conf/{name}/{path.name}`")
    from rndf.config_store import SCHEMAS, schema

    lines += ["## Structured configs", "",
              "The settings dataclasses the configs above start from (`- /schema/<name>@<key>` in a defaults "
              "list): each default is set here, in the dataclass, and the YAML sets only what it changes; a key "
              "a dataclass does not have is an error when the config is composed (rndf/config_store.py).", ""]
    for name in SCHEMAS:
        lines += schema_section(name, schema(name))
    return "\n".join(lines).rstrip() + "\n"
