#!/usr/bin/env python3
"""Checks what the crates' READMEs say against the workspace (issue 22, item 4), as rerun checks
its forbidden dependencies:

1. **May depend on.** Every normal dependency of a crate (its Cargo.toml) is named in the
   "May depend on" section of its README, before "**Never**"; nothing named in the sentence
   that "**Never**" begins (a workspace crate, rapier, Python) is in the crate's dependency
   tree, however deep.
2. **Paths.** Every file path a README or a doc under docs/ names in backticks or links exists
   (relative to the file, to the crate's ``src/``, or to the repository).
3. **No import circle between files.** In each crate, the files that name each other
   (``use`` trees, ``crate::``/``super::``/``self::`` paths, a child module's items; a
   re-export followed to the file that defines the item; test modules left out) form no
   cycle: a file's dependencies can be read before it. A submodule naming its own parent's
   items is not a circle (the module and its submodules are one unit).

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
ALIASES = {"rapier": "rapier3d-f64", "python": "pyo3", "cli": "fgil-cli"}
#: How a README allows a crate only as a dev-dependency ("fgil-study for the tests only").
TESTS_ONLY = re.compile(r"([\w-]+) (?:for the tests only|only for the tests|for its tests only)")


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
        tests_only = set(TESTS_ONLY.findall(allowed))
        for dep in pkg["dependencies"]:
            if dep["kind"] is None and (dep["name"] in tests_only or not named(allowed, dep["name"])):
                found.append(f"{pkg['name']} depends on {dep['name']}, which its README's 'May depend on' does not allow")
        forbidden = {n for n in crate_names if named(never, n)}
        if re.search(r"\banother fgil crate\b", never):
            forbidden |= crate_names - {pkg["name"]}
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
    if not token or token.startswith(("http", "-", "/", "~", "$", ".", "target/")) or any(c in token for c in "*<>{}=|,"):
        return None
    if re.search(r"(^|/)[A-Z][A-Z_0-9]+(/|\.|$)", token):  # DIR/report.json, LOG.mcap
        return None
    if token.endswith("/") or token.endswith(SUFFIXES):
        return token if ("/" in token or token.endswith(SUFFIXES)) else None
    return None


def tracked_files() -> list[str]:
    """Every file git tracks (what a fresh clone has), as ``/path`` from the repository."""
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    files = [f for f in out.split("\0") if f]
    folders = {"/" + "/".join(f.split("/")[:k]) for f in files for k in range(1, f.count("/") + 1)}
    return ["/" + f for f in files] + sorted(folders)


#: A Rust path in backticks that names an item of one of the crates (`fgil_sim::frames::x`).
RUST_PATH = re.compile(r"`(fgil_\w+(?:::[\w{}, ]+)+)")
#: What defines an item in a module's file.
DEFINES = r"(?:fn|struct|enum|const|static|trait|type|mod|union)\s+{name}\b"


def check_rust_path(path: list[str]) -> str | None:
    """Why the Rust path ``path`` (``["fgil_sim", "frames", "start_angles"]``) names nothing,
    or None. Only the module files and the first item after them are checked (a method of a
    type is not)."""
    src = ROOT / "crates" / path[0].replace("_", "-") / "src"
    if not src.is_dir():
        return None  # not one of ours (fgil_py's Python names are the stubs')
    found = module_file(src, path[1:])
    if found is None:
        return "no such module"
    file, rest = found
    if not rest:
        return None
    text, _ = strip(file.read_text())
    item = rest[0]
    if re.search(DEFINES.format(name=re.escape(item)), text):
        return None
    for m in re.finditer(r"\bpub(?:\([^)]*\))?\s+use\s+([^;]+);", text):
        if any(p and p[-1] == item for p in expand(m.group(1))):
            return None
    return f"{file.relative_to(ROOT)} defines no {item}"


def check_paths() -> list[str]:
    docs = [ROOT / "README.md", *sorted((ROOT / "crates").glob("*/README.md")), *sorted((ROOT / "docs").rglob("*.md"))]
    everywhere = tracked_files()
    found = []
    for doc in docs:
        crate = doc.parent if doc.parent.parent == ROOT / "crates" else None
        bases = [doc.parent, doc.parent / "src", ROOT, ROOT / "python"]
        tracked = lambda p: any(f == "/" + p.relative_to(ROOT).as_posix().rstrip("/") for f in everywhere) if p.is_relative_to(ROOT) else False  # noqa: E731
        for line_no, line in enumerate(doc.read_text().splitlines(), 1):
            for m in TOKEN.finditer(line):
                path = candidate(m.group(1) or m.group(2))
                if path is None or ("/" not in path and not path.endswith(SOURCES)):
                    continue  # a bare `summary.json` is an output, not checked
                clean = path.rstrip("/")
                if any(tracked((b / clean).resolve()) for b in bases):
                    continue
                # the tail of a tracked path (`robot/crane_x7.rs`, a file by its crate's
                # layout); a crate README's `src/`, `tests/`, `benches/` are its own
                own = crate is not None and clean.split("/")[0] in ("src", "tests", "benches")
                if not own and any(f.endswith("/" + clean) for f in everywhere):
                    continue
                found.append(f"{doc.relative_to(ROOT)}:{line_no}: names {path}, which does not exist")
            for m in RUST_PATH.finditer(line):
                for p in expand(m.group(1)):
                    why = check_rust_path(p)
                    if why is not None:
                        found.append(f"{doc.relative_to(ROOT)}:{line_no}: names {'::'.join(p)}: {why}")
    return found


def module_file(src: Path, parts: list[str]) -> tuple[Path, list[str]] | None:
    """The file that defines the longest prefix of the module path ``parts`` under ``src``,
    and the rest of the path (the item in it)."""
    for n in range(len(parts), -1, -1):
        base = src.joinpath(*parts[:n]) if n else src / "lib"
        for f in (base.with_suffix(".rs"), base / "mod.rs"):
            if f.exists():
                return f, parts[n:]
    return None


def module_path(src: Path, f: Path) -> list[str]:
    """The module path of file ``f`` (``src/a/mod.rs`` and ``src/a.rs``: ``["a"]``)."""
    parts = list(f.relative_to(src).with_suffix("").parts)
    return parts[:-1] if parts and parts[-1] in ("mod", "lib") else parts


def strip(text: str) -> tuple[str, set[str]]:
    """``text`` without comments and test items, and the names of the test modules it declares
    out of line (``#[cfg(test)] mod tests;``)."""
    text = re.sub(r"/\*.*?\*/", "", re.sub(r"//[^\n]*", "", text), flags=re.S)
    text = re.sub(r'r(#*)".*?"\1', '""', text, flags=re.S)  # raw strings first: r#"{"a":1}"#
    text = re.sub(r"'(?:[^'\\\n]|\\.)'", "' '", text)  # a char literal, '"' too
    text = re.sub(r'"(?:[^"\\]|\\.)*"', '""', text, flags=re.S)
    tests = set(re.findall(r"#\[cfg\(test\)\]\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+(\w+)\s*;", text))
    while (m := re.search(r"#\[cfg\(test\)\]\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+\w+\s*\{", text)) is not None:
        depth, k = 1, m.end()
        while k < len(text) and depth:
            depth += {"{": 1, "}": -1}.get(text[k], 0)
            k += 1
        text = text[: m.start()] + text[k:]
    return text, tests


def expand(tree: str) -> list[list[str]]:
    """The paths of a `use` tree: ``a::{b, c::{d, e as f}}`` → ``[a,b], [a,c,d], [a,c,e]``."""
    tree = re.sub(r"\s+", "", re.sub(r"\s+as\s+\w+", "", tree))  # `e as f` names e
    out: list[list[str]] = []
    if tree.count("{") != tree.count("}"):
        return out  # not a whole tree (a path cut short in prose)

    def walk(prefix: list[str], t: str) -> None:
        if "{" not in t:
            out.append(prefix + [p for p in t.split("::") if p])
            return
        head, _, body = t.partition("{")
        base = prefix + [p for p in head.split("::") if p]
        body = body[: body.rindex("}")]
        depth, start = 0, 0
        for k, ch in enumerate(body + ","):
            depth += {"{": 1, "}": -1}.get(ch, 0)
            if ch == "," and depth == 0:
                part = body[start:k]
                start = k + 1
                if part:
                    walk(base, part)

    walk([], tree)
    return out


def imports(src: Path, f: Path) -> set[Path]:
    """The files of its crate that ``f`` names (outside test modules and comments); a name
    re-exported by a module (`pub use x::Y`) is followed to the file that defines it. A file
    naming its own ancestor (a child's `super::X`) is not counted: a module and its
    submodules are one unit, the parent's items theirs."""
    text, _ = strip(f.read_text())
    here = module_path(src, f)
    children = set(re.findall(r"\bmod\s+(\w+)\s*;", text))
    paths: list[list[str]] = []
    for m in re.finditer(r"\buse\s+([^;]+);", text):
        paths += expand(m.group(1))
    body = re.sub(r"\buse\s+[^;]+;", "", text)
    paths += [m.group(0).split("::") for m in re.finditer(r"\b(?:crate|super|self)(?:::\w+)+", body)]
    found = set()
    for path in paths:
        target = resolve(src, here, children, path)
        if target is not None and target != f and not is_ancestor(src, target, f):
            found.add(target)
    return found


def absolute(here: list[str], children: set[str], path: list[str]) -> list[str] | None:
    """``path`` as a path from the crate's root, or None when it is another crate's."""
    if not path:
        return None
    if path[0] == "crate":
        return path[1:]
    if path[0] in ("self", "super"):
        base = list(here)
        while path and path[0] in ("self", "super"):
            base = base[:-1] if path[0] == "super" else base
            path = path[1:]
        return base + path
    return here + path if path[0] in children else None


def resolve(src: Path, here: list[str], children: set[str], path: list[str], depth: int = 0) -> Path | None:
    """The file that defines what ``path`` names, following up to 3 re-exports."""
    parts = absolute(here, children, path)
    found = module_file(src, parts) if parts is not None else None
    if found is None:
        return None
    file, rest = found
    if not rest or depth >= 3:
        return file
    text, _ = strip(file.read_text())
    for m in re.finditer(r"\bpub(?:\([^)]*\))?\s+use\s+([^;]+);", text):
        for p in expand(m.group(1)):
            if p and p[-1] == rest[0]:
                mod_here = module_path(src, file)
                kids = set(re.findall(r"\bmod\s+(\w+)\s*;", text))
                return resolve(src, mod_here, kids, p + rest[1:], depth + 1) or file
    return file


def is_ancestor(src: Path, a: Path, f: Path) -> bool:
    """Whether file ``a`` is the module of an ancestor of file ``f``'s module."""
    pa, pf = module_path(src, a), module_path(src, f)
    return len(pa) < len(pf) and pf[: len(pa)] == pa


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


def crate_graph(src: Path) -> dict[Path, set[Path]]:
    """Each source file of a crate and the files it imports; test modules declared out of line
    (``#[cfg(test)] mod tests;``) left out."""
    files = list(src.rglob("*.rs"))
    tests = set()
    for f in files:
        for name in strip(f.read_text())[1]:
            base = src.joinpath(*module_path(src, f), name)
            tests |= {base.with_suffix(".rs"), base / "mod.rs"}
    return {f: imports(src, f) for f in files if f not in tests}


def check_circles() -> list[str]:
    found = []
    for src in sorted((ROOT / "crates").glob("*/src")):
        graph = crate_graph(src)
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
