"""scripts/check_crates.py finds what it is for: a dependency a README does not allow, one it
forbids deep in the tree, a path a doc names that is not there (and the repository as it is
passes: scripts/test.sh runs it)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("check_crates", ROOT / "scripts" / "check_crates.py")
assert spec is not None and spec.loader is not None
check = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check)


def fake_workspace(tmp_path: Path, readme: str) -> dict:
    """`cargo metadata` of a workspace of two crates: `drv` (with ``readme``) depends on
    `mid`, which depends on `rapier3d-f64`."""
    (tmp_path / "drv").mkdir()
    (tmp_path / "drv" / "README.md").write_text(readme)
    pkg = lambda name, deps: {"id": name, "name": name, "manifest_path": str(tmp_path / name / "Cargo.toml"), "dependencies": [{"name": d, "kind": None} for d in deps]}  # noqa: E731
    node = lambda name, deps: {"id": name, "deps": [{"pkg": d, "dep_kinds": [{"kind": None}]} for d in deps]}  # noqa: E731
    return {
        "packages": [pkg("drv", ["mid"]), pkg("mid", ["rapier3d-f64"]), pkg("rapier3d-f64", [])],
        "workspace_members": ["drv"],
        "resolve": {"nodes": [node("drv", ["mid"]), node("mid", ["rapier3d-f64"]), node("rapier3d-f64", [])]},
    }


def test_a_dependency_the_readme_does_not_name_is_found(tmp_path):
    meta = fake_workspace(tmp_path, "# drv\n\n## May depend on\nnothing. **Never** on Python.\n")
    assert check.check_dependencies(meta) == ["drv depends on mid, which its README's 'May depend on' does not name"]


def test_a_forbidden_crate_deep_in_the_tree_is_found(tmp_path):
    meta = fake_workspace(tmp_path, "# drv\n\n## May depend on\nmid. **Never** on the simulator (rapier). Rapier is fine in its tests.\n")
    assert check.check_dependencies(meta) == ["drv depends (perhaps through others) on rapier3d-f64, which its README forbids"]
    ok = fake_workspace(tmp_path, "# drv\n\n## May depend on\nmid. **Never** on Python.\n")
    assert check.check_dependencies(ok) == []


def test_what_is_a_path_and_what_is_not():
    assert check.candidate("crates/fgil-hw/src/plant.rs::tests") == "crates/fgil-hw/src/plant.rs"
    assert check.candidate("plant.rs") == "plant.rs"
    for not_a_path in ("--out", "fgil_core::robot", "DIR/report.json", "/dev/ttyUSB0", "https://x/y.md", "*.rs", "a,b"):
        assert check.candidate(not_a_path) is None, not_a_path


def test_files_that_import_each_other_are_found(tmp_path):
    src = tmp_path / "crates" / "c" / "src"
    (src / "a").mkdir(parents=True)
    (src / "lib.rs").write_text("pub mod a;\npub mod b;\n")
    (src / "a" / "mod.rs").write_text("mod inner;\nuse crate::b::B;\n")
    (src / "a" / "inner.rs").write_text("pub struct X; // crate::b::B in a comment is no import\n")
    (src / "b.rs").write_text("use crate::a::inner::X;\n#[cfg(test)]\nmod t { use crate::a::A; }\n")
    graph = {f: check.imports(src, f) for f in src.rglob("*.rs")}
    assert check.cycles(graph) == []  # a -> b -> a/inner; the test module's a is left out
    (src / "b.rs").write_text("use crate::a::A;\n")
    graph = {f: check.imports(src, f) for f in src.rglob("*.rs")}
    assert [sorted(p.name for p in c) for c in check.cycles(graph)] == [["b.rs", "mod.rs"]]


def test_the_repository_passes():
    assert check.check_paths() == []
    assert check.check_circles() == []
