"""Shipped templates (maskgen.templates): the packaged copy, names, references, copies."""
from __future__ import annotations

from pathlib import Path, PurePosixPath

import pytest

from maskgen import templates as T
from maskgen.errors import OutputExistsError, TemplateError

ROOT = Path(__file__).resolve().parents[1]
SYNC = ("rsync -a --delete --exclude devices --exclude '*.py' templates/ "
        "maskgen/data/templates/")


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.suffix != ".py" and p.relative_to(folder).parts[0] not in T.NOT_SHIPPED
            and "__pycache__" not in p.parts}


def test_packaged_templates_are_the_repository_templates():
    """``maskgen/data/templates`` (what ``pip install .`` ships) = ``templates/`` minus
    device profiles and scripts, byte for byte."""
    repo, shipped = _tree(ROOT / "templates"), _tree(T.TEMPLATE_ROOT)
    assert repo, "templates/ is empty"
    differ = sorted(k for k in repo.keys() | shipped.keys() if repo.get(k) != shipped.get(k))
    assert not differ, f"maskgen/data/templates differs from templates/ in {differ}; run: {SYNC}"


def test_package_data_globs_cover_every_shipped_file():
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    suffixes = {p.suffix for p in T.TEMPLATE_ROOT.rglob("*") if p.is_file()}
    for suffix in suffixes:
        assert f'"data/templates/**/*{suffix}"' in text, f"pyproject.toml does not ship *{suffix}"


def test_catalogue_names_kinds_and_descriptions():
    names = {t.name: t for t in T.shipped_templates(data=True)}
    assert {"cone", "anticone", "array", "bistrip", "snap", "fig5a-ii-sphere",
            "three-shapes", "blob.csv", "demo_material.csv"} <= set(names)
    assert len(names) == len(T.shipped_templates(data=True)), "two templates share a name"
    assert names["cone"].kind == "cone" and names["fig5b-ii-cylinder"].kind == "disk"
    assert names["three-shapes"].kind == "sequence" and names["blob.csv"].is_data
    assert names["cone"].description == "four-wedge cone"  # citation and prefix stripped
    assert all(t.description for t in names.values())
    assert not any(t.is_data for t in T.shipped_templates())


def test_find_by_stem_or_path_and_unknown_names_listed():
    assert T.find_template("disk/fig5a-ii-sphere").name == "fig5a-ii-sphere"
    assert T.find_template("disk/fig5a-ii-sphere.toml").name == "fig5a-ii-sphere"
    with pytest.raises(TemplateError, match="not a shipped template.*cone"):
        T.find_template("pyramid")


def test_resolve_template_prefers_files_and_paths(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert T.resolve_template("cone") == T.TEMPLATE_ROOT / "cone.toml"
    assert T.resolve_template("mine/cone.toml") == Path("mine/cone.toml")
    Path("cone").write_text("pattern = 'cone'\n")
    assert T.resolve_template("cone") == Path("cone")
    with pytest.raises(TemplateError, match="neither a template file nor a shipped template"):
        T.resolve_template("pyramid")
    with pytest.raises(TemplateError, match="is a data file"):
        T.resolve_template("blob.csv")


def test_every_reference_of_every_shipped_template_is_shipped():
    for t in T.shipped_templates():
        files = T.template_files(t.name)
        assert files[0] == t.relative
        assert all((T.TEMPLATE_ROOT / f).is_file() for f in files)
    assert T.template_files("snap") == (PurePosixPath("snap.toml"), PurePosixPath("data/blob.csv"))
    assert set(T.template_files("three-shapes")) == {
        PurePosixPath(p) for p in ("sequences/three-shapes.toml", "cone.toml",
                                   "disk/fig5a-ii-sphere.toml", "anticone.toml")}


def test_copy_keeps_the_layout_and_its_references(tmp_path):
    written = T.copy_template("fig5a-iii-profile", tmp_path / "mine")
    assert written == [tmp_path / "mine/disk/fig5a-iii-profile.toml",
                       tmp_path / "mine/data/wavy_profile.csv"]
    for path, rel in zip(written, T.template_files("fig5a-iii-profile")):
        assert path.read_bytes() == (T.TEMPLATE_ROOT / rel).read_bytes()


def test_copy_never_overwrites_without_force_and_writes_nothing_then(tmp_path):
    dest = tmp_path / "run"
    (dest / "cone.toml").parent.mkdir()
    (dest / "cone.toml").write_text("mine")
    with pytest.raises(OutputExistsError, match="cone.toml exists; pass --force"):
        T.copy_template("three-shapes", dest)
    assert sorted(p.name for p in dest.rglob("*")) == ["cone.toml"]  # not even the others
    assert (dest / "cone.toml").read_text() == "mine"
    T.copy_template("three-shapes", dest, force=True)
    assert (dest / "cone.toml").read_bytes() == (T.TEMPLATE_ROOT / "cone.toml").read_bytes()


def test_copy_to_a_toml_name_only_for_self_contained_templates(tmp_path):
    assert T.copy_template("cone", tmp_path / "my-cone.toml") == [tmp_path / "my-cone.toml"]
    with pytest.raises(TemplateError, match="refers to data/blob.csv by relative path"):
        T.copy_template("snap", tmp_path / "my-snap.toml")
    assert not (tmp_path / "my-snap.toml").exists()
