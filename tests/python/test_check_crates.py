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
    (tmp_path / "drv").mkdir(exist_ok=True)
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
    assert check.check_dependencies(meta) == ["drv depends on mid, which its README's 'May depend on' does not allow"]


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


def graph_of(tmp_path: Path, files: dict[str, str]) -> list[list[str]]:
    """The circles of a crate made of ``files`` (path under src: text), as sorted file lists."""
    src = tmp_path / "crates" / "c" / "src"
    for name, text in files.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(text)
    return [sorted(str(p.relative_to(src)) for p in c) for c in check.cycles(check.crate_graph(src))]


def test_files_that_import_each_other_are_found(tmp_path):
    lib = "pub mod a;\npub mod b;\n#[cfg(test)]\nmod tests;\n"
    # a -> b -> a/inner; a comment, a string, a test module and a child naming its parent are
    # no imports
    assert graph_of(tmp_path / "1", {
        "lib.rs": lib,
        "a/mod.rs": "mod inner;\nuse crate::b::B;\npub struct A;\n",
        "a/inner.rs": "pub struct X; // crate::b::B\nconst S: &str = \"crate::b::B\";\nuse super::A;\n",
        "b.rs": "use crate::a::inner::X;\npub struct B;\n#[cfg(test)]\nmod t { use crate::a::A; }\n",
        "tests.rs": "use crate::a::A;\nuse crate::b::B;\n",
    }) == []
    # grouped imports, and a name re-exported by a module followed to its file
    assert graph_of(tmp_path / "2", {
        "lib.rs": lib,
        "a/mod.rs": "mod inner;\npub use inner::X;\n",
        "a/inner.rs": "use crate::{b::{B as Bee}, c};\npub struct X;\n",
        "b.rs": "use crate::a::X;\npub struct B;\n",
    }) == [["a/inner.rs", "b.rs"]]


def test_a_rust_path_a_doc_names_must_name_an_item():
    assert check.check_rust_path(["fgil_sim", "frames", "start_angles"]) is None
    assert check.check_rust_path(["fgil_hw", "plant", "MAX_START_TOLERANCE_RAD"]) is None  # re-exported
    assert "defines no start_angles" in check.check_rust_path(["fgil_sim", "scene", "start_angles"])
    assert check.check_rust_path(["fgil_sim", "no_such_module", "x"]) is not None
    assert check.expand("a::{b, c::{d, e as f}, Pass::check}") == [["a", "b"], ["a", "c", "d"], ["a", "c", "e"], ["a", "Pass", "check"]]


def test_a_crate_allowed_for_the_tests_only_is_not_allowed_as_a_dependency(tmp_path):
    meta = fake_workspace(tmp_path, "# drv\n\n## May depend on\nmid for the tests only. **Never** on Python.\n")
    assert check.check_dependencies(meta) == ["drv depends on mid, which its README's 'May depend on' does not allow"]


def test_the_repository_passes():
    assert check.check_dependencies(check.metadata()) == []
    assert check.check_paths() == []
    assert check.check_circles() == []
