"""Atomic outputs: a file appears under its name whole or not at all."""

import pytest

from rotsins_mj.io.atomic import atomic, part_path, write_text_atomic


def test_written_whole_then_renamed(tmp_path):
    p = tmp_path / "summary.json"
    write_text_atomic(p, "{}")
    assert p.read_text() == "{}" and sorted(x.name for x in tmp_path.iterdir()) == ["summary.json"]
    assert part_path(tmp_path / "a.png", keep_suffix=True).name == "a.png.part.png"


@pytest.mark.parametrize("suffix", [False, True])
def test_a_failed_write_leaves_no_file(tmp_path, suffix):
    p = tmp_path / "run.h5"
    with pytest.raises(RuntimeError):
        with atomic(p, keep_suffix=suffix) as tmp:
            tmp.write_text("half")
            raise RuntimeError("disk full")
    assert not p.exists() and not part_path(p, suffix).exists() and list(tmp_path.iterdir()) == []
