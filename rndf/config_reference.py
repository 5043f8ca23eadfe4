"""docs/configuration.md generated from conf/: every config group with its options, and every key
of every config file with its default and the comment written beside it.

    text = configuration_markdown(Path("conf"))    # what `python -m pipelines.report` writes

The YAML files are the single source: values are read with PyYAML (interpolations such as
`${task.name}` shown as written), comments from the line of the key (or the comment lines just
above it).
"""

from __future__ import annotations

import re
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
    return "\n".join(lines).rstrip() + "\n"
