"""Atomic output: a failed write leaves neither a partial file nor a temporary one behind."""

import numpy as np
import pytest

from sumo_vring.core.atomic import atomic_write, replacing


def test_failed_write_keeps_the_old_file_and_leaves_no_temp(tmp_path):
    target = tmp_path / "energy_map.csv"
    target.write_text("old\n")

    def broken(fh):
        fh.write("half a row")
        raise KeyboardInterrupt   # Ctrl-C mid-write

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, broken)
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["energy_map.csv"]


def test_replacing_keeps_the_suffix_for_format_sniffing_writers(tmp_path):
    target = tmp_path / "chart.npz"
    with replacing(target) as tmp:
        assert tmp.suffix == ".npz" and tmp.parent == tmp_path
        np.savez_compressed(tmp, x=np.arange(3))   # would append ".npz" to any other name
    assert np.array_equal(np.load(target)["x"], np.arange(3))
    assert [p.name for p in tmp_path.iterdir()] == ["chart.npz"]
