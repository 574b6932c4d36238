"""Output safety: atomic writes honour the umask like open(), output directories, and the layer of --out errors."""

from __future__ import annotations

import argparse
import os
import pickle
import stat

import pytest

from cac_design.cli import as_cli_error, main
from cac_design.errors import InputError
from cac_design.io import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    check_out_dir,
    current_umask,
    prepare_out_dir,
)


def _mode(p) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


@pytest.fixture
def umask():
    """Set the process umask for one test and restore it afterwards."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda m: os.umask(m)
    os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002, 0o027])
def test_new_files_and_directories_get_the_plain_open_mode(tmp_path, umask, mask):
    umask(mask)
    assert current_umask() == mask
    ref = tmp_path / "ref.txt"
    with open(ref, "w") as fh:  # what a plain open() gives: the independent truth
        fh.write("x")
    ref_dir = tmp_path / "ref-dir"
    ref_dir.mkdir()
    out = prepare_out_dir(tmp_path / "a" / "b", ["x.json"], force=False)
    written = [
        atomic_write_text(out / "x.txt", "x"),
        atomic_write_bytes(out / "x.bin", b"x"),
        atomic_write_json(out / "x.json", {"a": 1}),
        atomic_write_text(tmp_path / "new" / "y.txt", "y"),
    ]
    for p in written:
        assert _mode(p) == _mode(ref) == 0o666 & ~mask, p
    for d in (tmp_path / "a", out, tmp_path / "new"):
        assert _mode(d) == _mode(ref_dir) == 0o777 & ~mask, d
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporary file left behind


def test_an_existing_file_keeps_its_mode_like_open(tmp_path, umask):
    umask(0o022)
    p = tmp_path / "r.md"
    p.write_text("old")
    os.chmod(p, 0o640)
    atomic_write_text(p, "new")
    assert p.read_text() == "new" and _mode(p) == 0o640


def test_out_dir_errors_name_the_library_field(tmp_path):
    (tmp_path / "report.md").write_text("keep")
    with pytest.raises(InputError) as ei:
        check_out_dir(tmp_path, ["report.md", "other"], force=False)
    assert ei.value.field == "out" and "report.md" in ei.value.reason
    assert check_out_dir(tmp_path, ["report.md"], force=True) == tmp_path
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(InputError) as ei:
        prepare_out_dir(f, [], force=True)
    assert ei.value.field == "out" and "not a directory" in ei.value.reason
    assert (tmp_path / "report.md").read_text() == "keep"


def test_cli_maps_out_for_every_command(tmp_path, capsys):
    err = as_cli_error(argparse.Namespace(), InputError("out", "d", "already holds x; pass force=True to overwrite"))
    assert str(err) == "--out: already holds x; pass --force to overwrite (got 'd')"
    assert as_cli_error(argparse.Namespace(), InputError("h_m", 1, "r")).field == "h_m"  # unknown: unchanged
    (tmp_path / "summary.json").write_text("{}")
    assert main(["simulate", "--scenario", "A", "--out", str(tmp_path)]) == 2  # a command whose module has no map
    line = capsys.readouterr().err.strip()
    assert line.startswith("cac-design simulate: error: --out:") and "--force" in line
    (tmp_path / "result.json").write_text("{}")
    assert main(["lmi", "--out", str(tmp_path), "--method", "closed-form"]) == 2
    assert capsys.readouterr().err.startswith("cac-design lmi: error: --out:")


def test_input_error_survives_pickling():
    e = pickle.loads(pickle.dumps(InputError("sweep axis hm", -1.0, "must be > 0")))
    assert (e.field, e.value, e.reason, str(e)) == (
        "sweep axis hm",
        -1.0,
        "must be > 0",
        "sweep axis hm: must be > 0 (got -1.0)",
    )
