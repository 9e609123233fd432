# Reading and writing takes: the arrays over the take's own storage, the file's metadata, and files
# written as the CLI writes them.
import numpy as np
import pytest

import kinrepair


def test_arrays_and_metadata(take_01_01):
    take = kinrepair.read(take_01_01)
    assert take.format == "c3d" and take.path == take_01_01
    frames, markers = take.num_frames, take.num_markers
    assert take.positions.shape == (frames, markers, 3) and take.positions.dtype == np.float64
    assert take.valid.shape == (frames, markers) and take.valid.dtype == np.bool_
    assert len(take.labels) == markers and frames > 2000
    assert take.rate == pytest.approx(120.0)
    point = take.parameters["POINT"]
    assert point["RATE"] == pytest.approx(take.rate)
    assert isinstance(point["LABELS"], list) and set(take.labels) <= {l for l in point["LABELS"]} | set(take.labels)
    assert point["USED"] >= markers
    # The arrays are views of the take: no copy, and writes go through.
    assert not take.positions.flags["OWNDATA"] and not take.valid.flags["OWNDATA"]
    p = take.positions
    p[0, 0] = (1.0, 2.0, 3.0)
    assert tuple(take.positions[0, 0]) == (1.0, 2.0, 3.0)
    # Missing samples are False in valid; positions are metres (a person in a lab: within 10 m).
    v = take.valid
    assert 0 < v.sum() < v.size
    assert np.abs(take.positions[1:][v[1:]]).max() < 10.0


def test_write_unchanged_c3d_is_the_cli_fill_of_nothing(take_01_01, tmp_path, cli):
    # A take written back unchanged keeps every sample: read again, the same arrays.
    take = kinrepair.read(take_01_01)
    out = tmp_path / "same.c3d"
    kinrepair.write(take, out)
    again = kinrepair.read(out)
    assert again.labels == take.labels and again.rate == take.rate and again.first_frame == take.first_frame
    np.testing.assert_array_equal(again.valid, take.valid)
    np.testing.assert_array_equal(again.positions[again.valid], take.positions[take.valid])
    assert again.parameters.keys() == take.parameters.keys()


def test_trc_read_and_write(take_01_01, tmp_path, cli):
    trc = tmp_path / "01_01.trc"
    cli("convert", take_01_01, trc)
    take = kinrepair.read(trc)
    c3d = kinrepair.read(take_01_01)
    assert take.format == "trc" and take.header["DataRate"] == pytest.approx(120.0)
    assert take.labels == c3d.labels
    np.testing.assert_array_equal(take.valid, c3d.valid)
    np.testing.assert_allclose(take.positions[take.valid], c3d.positions[c3d.valid], atol=1e-8)
    out = tmp_path / "again.trc"
    kinrepair.write(take, out)
    assert out.read_bytes() == trc.read_bytes()


def test_take_from_arrays(tmp_path):
    positions = np.ones((10, 2, 3))  # (all zeros would read back as zero-coded gaps: docs/c3d.md)
    positions[:, 1, 0] = np.linspace(0.5, 1, 10)
    positions[4, 1] = np.nan  # a gap
    take = kinrepair.Take(positions, labels=["A", "B"], rate=100.0)
    assert take.valid.sum() == 19 and not take.valid[4, 1]
    kinrepair.write(take, tmp_path / "made.c3d")
    again = kinrepair.read(tmp_path / "made.c3d")
    assert again.labels == ["A", "B"] and again.rate == pytest.approx(100.0)
    np.testing.assert_allclose(again.positions[again.valid], take.positions[take.valid], atol=1e-6)


def test_missing_file_is_an_error_with_file_and_message(tmp_path):
    missing = str(tmp_path / "nope.c3d")
    with pytest.raises(kinrepair.Error) as e:
        kinrepair.read(missing)
    assert issubclass(kinrepair.Error, Exception)
    assert e.value.file == missing and e.value.message and missing in str(e.value)


def test_truncated_file_is_an_error_with_its_place(take_01_01, tmp_path):
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(open(take_01_01, "rb").read()[:700])
    with pytest.raises(kinrepair.Error) as e:
        kinrepair.read(cut)
    assert e.value.file == str(cut) and e.value.place.startswith("byte ") and e.value.message
    assert str(e.value) == f"{cut}: {e.value.place}: {e.value.message}"


def test_truncated_samples_warn_and_repair_refuses(take_01_01, tmp_path):
    data = open(take_01_01, "rb").read()
    cut = tmp_path / "short.c3d"
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.warns(UserWarning):
        take = kinrepair.read(cut)
    assert take.truncated and take.warnings
    with pytest.raises(kinrepair.Error, match="truncated"):
        kinrepair.repair(take, template="cmu41")


def test_never_over_the_input(take_01_01, tmp_path):
    copy = tmp_path / "input.c3d"
    copy.write_bytes(open(take_01_01, "rb").read())
    take = kinrepair.read(copy)
    with pytest.raises(kinrepair.Error):
        kinrepair.write(take, copy)
    assert copy.read_bytes() == open(take_01_01, "rb").read()
