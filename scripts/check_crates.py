#!/usr/bin/env python3
"""Checks what the crates' READMEs say against the workspace (issue 22, item 4), as rerun checks
its forbidden dependencies:

1. **May depend on.** Every normal dependency of a crate (its Cargo.toml) is named in the
   "May depend on" section of its README, before "**Never**"; nothing named in the sentence
   that "**Never**" begins (a workspace crate, rapier, Python) is in the crate's dependency
   tree, however deep.
2. **Paths.** Every file path a README or a doc under docs/ names in backticks or links exists
   (relative to the file, to the crate's ``src/``, or to the repository).
3. **No import circle between files.** In each crate, the files that name each other through
   ``crate::`` and ``super::`` paths (test modules left out) form no cycle: a file's
   dependencies can be read before it.

Needs only ``cargo metadata`` (no build). Exit status 1 with every finding printed.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Words of a "Never" clause that name packages which are not crates of the workspace.
ALIASES = {"rapier": "rapier3d-f64", "python": "pyo3"}


def metadata() -> dict:
    out = subprocess.run(["cargo", "metadata", "--format-version", "1", "--locked"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def section(readme: Path) -> tuple[str, str]:
    """The README's "May depend on" section, split at "**Never**": (allowed, never)."""
    text = readme.read_text()
    m = re.search(r"^## May depend on\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    if m is None:
        return "", ""
    allowed, _, never = m.group(1).partition("**Never**")
    return allowed, re.split(r"\.\s", never, maxsplit=1)[0]  # the clause: one sentence


def named(text: str, name: str) -> bool:
    """Whether ``text`` names the package ``name`` as a word (``-`` and ``_`` alike)."""
    alt = "[-_]".join(re.escape(part) for part in re.split("[-_]", name))
    return re.search(rf"(?<![\w-]){alt}(?![\w-])", text, re.I) is not None


def tree(meta: dict, pkg_id: str) -> set[str]:
    """The names of every package in ``pkg_id``'s normal dependency tree."""
    nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
    names = {p["id"]: p["name"] for p in meta["packages"]}
    seen, todo = set(), [pkg_id]
    while todo:
        for dep in nodes[todo.pop()]["deps"]:
            normal = any(k["kind"] is None for k in dep["dep_kinds"])
            if normal and dep["pkg"] not in seen:
                seen.add(dep["pkg"])
                todo.append(dep["pkg"])
    return {names[i] for i in seen}


def check_dependencies(meta: dict) -> list[str]:
    members = {p["id"]: p for p in meta["packages"] if p["id"] in meta["workspace_members"]}
    crate_names = {p["name"] for p in members.values()}
    found = []
    for pid, pkg in sorted(members.items(), key=lambda kv: kv[1]["name"]):
        readme = Path(pkg["manifest_path"]).parent / "README.md"
        allowed, never = section(readme)
        if not allowed:
            found.append(f"{readme.relative_to(ROOT)}: no '## May depend on' section")
            continue
        for dep in pkg["dependencies"]:
            if dep["kind"] is None and not named(allowed, dep["name"]):
                found.append(f"{pkg['name']} depends on {dep['name']}, which its README's 'May depend on' does not name")
        forbidden = {n for n in crate_names if named(never, n)}
        forbidden |= {pkg_name for word, pkg_name in ALIASES.items() if named(never, word)}
        for bad in sorted(forbidden & tree(meta, pid)):
            found.append(f"{pkg['name']} depends (perhaps through others) on {bad}, which its README forbids")
    return found


#: A backticked token or a link target that looks like a path of this repository.
TOKEN = re.compile(r"`([^`\s]+)`|\]\(([^)\s#]+)")
#: What a bare file name is checked for: the project's sources and docs.
SOURCES = (".rs", ".md", ".sh", ".pyi")
SUFFIXES = (".rs", ".md", ".py", ".sh", ".toml", ".json", ".urdf", ".yaml", ".safetensors", ".pyi", ".txt", ".ttf")


def candidate(token: str) -> str | None:
    """The path in ``token``, or None when it is not one (a URL, an option, a Rust path, a
    placeholder in capitals, an absolute or home path, a glob)."""
    token = token.split("::")[0].rstrip(".,:;")
    if not token or token.startswith(("http", "-", "/", "~", "$", ".")) or any(c in token for c in "*<>{}=|,"):
        return None
    if re.search(r"(^|/)[A-Z][A-Z_0-9]+(/|\.|$)", token):  # DIR/report.json, LOG.mcap
        return None
    if token.endswith("/") or token.endswith(SUFFIXES):
        return token if ("/" in token or token.endswith(SUFFIXES)) else None
    return None


def files_under(top: Path) -> list[str]:
    """Every file and folder under ``top`` (relative, with a leading ``/``), build outputs and
    environments left out."""
    skip = {"target", ".venv", ".git", "vendor", "node_modules", "__pycache__"}
    rel = (p.relative_to(top) for p in top.rglob("*"))
    return ["/" + r.as_posix() for r in rel if not skip & set(r.parts)]


def check_paths() -> list[str]:
    docs = [ROOT / "README.md", *sorted((ROOT / "crates").glob("*/README.md")), *sorted((ROOT / "docs").glob("*.md"))]
    everywhere = files_under(ROOT)
    found = []
    for doc in docs:
        bases = [doc.parent, doc.parent / "src", ROOT, ROOT / "python"]
        for line_no, line in enumerate(doc.read_text().splitlines(), 1):
            for m in TOKEN.finditer(line):
                path = candidate(m.group(1) or m.group(2))
                if path is None:
                    continue
                # where it says, or the tail of a path in the repository (`robot/crane_x7.rs`,
                # a source file named by its crate's layout); a bare name of a source file
                # (`plant.rs`) anywhere (a bare `summary.json` is an output, not checked)
                if "/" not in path and not path.endswith(SOURCES):
                    continue
                tail = "/" + path.rstrip("/")
                ok = any((b / path).exists() for b in bases) or any(f.endswith(tail) for f in everywhere)
                if not ok:
                    found.append(f"{doc.relative_to(ROOT)}:{line_no}: names {path}, which does not exist")
    return found


def module_file(src: Path, parts: list[str]) -> Path | None:
    """The file that defines the longest prefix of the module path ``parts`` under ``src``."""
    for n in range(len(parts), 0, -1):
        base = src.joinpath(*parts[:n])
        for f in (base.with_suffix(".rs"), base / "mod.rs"):
            if f.exists():
                return f
    return None


def imports(src: Path, f: Path) -> set[Path]:
    """The files of its crate that ``f`` names (outside its test module and comments)."""
    text = f.read_text().split("#[cfg(test)]")[0]
    text = re.sub(r"//[^\n]*", "", text)
    rel = f.relative_to(src).with_suffix("")
    here = [p for p in rel.parts if p not in ("mod", "lib")]
    found = set()
    for m in re.finditer(r"\b(crate|super)((?:::\w+)+)", text):
        rest = m.group(2).split("::")[1:]
        parts = rest if m.group(1) == "crate" else here[:-1] + rest
        target = module_file(src, parts)
        if target is not None and target != f:
            found.add(target)
    return found


def cycles(graph: dict[Path, set[Path]]) -> list[list[Path]]:
    """The strongly connected components of more than one file (Tarjan)."""
    index: dict[Path, int] = {}
    low: dict[Path, int] = {}
    stack: list[Path] = []
    found: list[list[Path]] = []

    def visit(v: Path) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(comp)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def check_circles() -> list[str]:
    found = []
    for src in sorted((ROOT / "crates").glob("*/src")):
        graph = {f: imports(src, f) for f in src.rglob("*.rs")}
        for comp in cycles(graph):
            names = ", ".join(sorted(str(f.relative_to(src)) for f in comp))
            found.append(f"{src.parent.name}: the files {names} import each other in a circle")
    return found


def main() -> int:
    found = check_dependencies(metadata()) + check_paths() + check_circles()
    for f in found:
        print(f, file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
