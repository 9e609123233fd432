# The repair and the other commands from Python against the CLI's outputs, bit for bit.
import json
import subprocess
import threading

import numpy as np
import pytest

import kinrepair


def without_timings(report):
    # The report's times differ from run to run; everything else must be the CLI's.
    report = json.loads(json.dumps(report))
    report["summary"].pop("seconds", None)
    report["summary"].pop("frames_per_second", None)
    return report


@pytest.fixture(scope="module")
def cli_repair(take_01_01, tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("cli-repair")
    cli("repair", take_01_01, "--template", "cmu41", "-o", d / "out.c3d", "--json", d / "out.json")
    return d


def test_repair_is_the_cli_repair_bit_for_bit(take_01_01, cli_repair, tmp_path):
    take = kinrepair.read(take_01_01)
    calls = []
    repaired, report = kinrepair.repair(take, template="cmu41", output=str(cli_repair / "out.c3d"),
                                        progress=lambda done, total: calls.append((done, total)))
    # The same repaired samples, and the same file.
    cli_take = kinrepair.read(cli_repair / "out.c3d")
    np.testing.assert_array_equal(repaired.valid, cli_take.valid)
    # (The file holds float millimetres: the metres read back are within a float's rounding.)
    np.testing.assert_allclose(repaired.positions[repaired.valid], cli_take.positions[cli_take.valid], rtol=0, atol=1e-6)
    kinrepair.write(repaired, tmp_path / "py.c3d")
    assert (tmp_path / "py.c3d").read_bytes() == (cli_repair / "out.c3d").read_bytes()
    # The report is the CLI's --json.
    assert without_timings(report) == without_timings(json.loads((cli_repair / "out.json").read_text()))
    assert report["summary"]["seconds"]["total"] > 0
    # Progress: frames solved, never backwards, ending at the total.
    assert calls and calls[-1][0] == calls[-1][1] > take.num_frames
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:]))
    # The input take is untouched.
    np.testing.assert_array_equal(take.valid, kinrepair.read(take_01_01).valid)


def test_final_solve_is_the_cli_bvh_and_gltf(take_01_01, tmp_path, cli):
    cli("repair", take_01_01, "--template", "cmu41", "-o", tmp_path / "cli.c3d", "--bvh", tmp_path / "cli.bvh",
        "--gltf", tmp_path / "cli.glb")
    repaired, report, motion = kinrepair.repair(kinrepair.read(take_01_01), template="cmu41", final_solve=True)
    kinrepair.write_bvh(motion, tmp_path / "py.bvh")
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    kinrepair.write_gltf(motion, tmp_path / "py.glb", markers=repaired, name="01_01")
    assert (tmp_path / "py.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()
    assert motion["globals"].shape[:2] == (repaired.num_frames, len(motion["joints"]))


def test_repair_keywords_are_the_cli_options(take_01_01, tmp_path, cli):
    cli("repair", take_01_01, "--template", "cmu41", "--gaps-only", "--max-gap", "0.5s", "--exclude", "LFHD,RFHD",
        "--refill-passes", "0", "-o", tmp_path / "cli.c3d", "--json", tmp_path / "cli.json")
    repaired, report = kinrepair.repair(kinrepair.read(take_01_01), template="cmu41", gaps_only=True, max_gap="0.5s",
                                        exclude=["LFHD", "RFHD"], refill_passes=0, output=str(tmp_path / "cli.c3d"))
    kinrepair.write(repaired, tmp_path / "py.c3d")
    assert (tmp_path / "py.c3d").read_bytes() == (tmp_path / "cli.c3d").read_bytes()
    assert without_timings(report) == without_timings(json.loads((tmp_path / "cli.json").read_text()))


def test_repair_errors_are_exceptions(take_01_01):
    take = kinrepair.read(take_01_01)
    with pytest.raises(kinrepair.Error, match="max-gap"):
        kinrepair.repair(take, template="cmu41", max_gap="soon")
    with pytest.raises(kinrepair.Error):
        kinrepair.repair(take, template="no-such-template")
    with pytest.raises(TypeError):
        kinrepair.repair(take, no_such_option=1)


@pytest.fixture(scope="module")
def broken_01_01(take_01_01, tmp_path_factory, cli):
    # 01_01's own gaps touch its first or last frame: a corrupted copy has gaps every fill fills.
    path = tmp_path_factory.mktemp("broken") / "broken.c3d"
    cli("corrupt", take_01_01, "-o", path, "--truth", path.with_suffix(".json"), "--seed", 1, "--profile", "gaps")
    return path


def test_refusals_are_the_cli_errors(broken_01_01, cli_path):
    # --max-invented 0 on a take with long gaps: the CLI's error line, as a kinrepair.Error.
    run = subprocess.run([cli_path, "-q", "repair", str(broken_01_01), "--template", "cmu41", "--max-invented", "0",
                          "-o", str(broken_01_01.with_name("x.c3d"))], capture_output=True, text=True)
    assert run.returncode == 1
    with pytest.raises(kinrepair.Error) as e:
        kinrepair.repair(kinrepair.read(broken_01_01), template="cmu41", max_invented=0.0)
    assert run.stderr.strip() == f"kinrepair: error: {e.value}" and "invented" in e.value.message
    assert e.value.file is None and e.value.place is None  # not an error about a file's bytes


@pytest.mark.parametrize("method", ["linear", "spline", "quintic", "pattern", "rigid", "pca", "polynomial"])
def test_fill_is_the_cli_fill(broken_01_01, tmp_path, cli, method):
    cli("fill", broken_01_01, "--method", method, "--max-gap", "60", "-o", tmp_path / "cli.c3d")
    filled, report = kinrepair.fill(kinrepair.read(broken_01_01), method, max_gap=60)
    assert report["method"] == method and report["filled_samples"] > 0
    kinrepair.write(filled, tmp_path / "py.c3d")
    assert (tmp_path / "py.c3d").read_bytes() == (tmp_path / "cli.c3d").read_bytes()


def test_fill_methods_listed():
    assert kinrepair.FILL_METHODS == ["linear", "spline", "quintic", "pattern", "rigid", "pca", "polynomial", "local"]


def test_solve_releases_the_gil_and_gives_arrays(take_01_01):
    take = kinrepair.read(take_01_01)
    ticks = 0
    done = threading.Event()
    result = {}

    def work():
        result.update(kinrepair.solve(take, template="cmu41", allow_missing=True, threads=1))
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():  # this thread runs while the solve does: the GIL is not held by it
        ticks += 1
        done.wait(0.001)
    t.join()
    assert ticks > 10
    frames = take.num_frames
    assert result["channels"].shape == (frames, len(result["channel_names"]))
    assert result["globals"].shape == (frames, len(result["joints"]), 4, 4)
    np.testing.assert_allclose(result["globals"][:, :, 3, :], np.broadcast_to([0, 0, 0, 1], (frames, len(result["joints"]), 4)))
    assert 0 < result["marker_rms"] < 0.05


def test_solve_bvh_is_the_cli_solve(take_01_01, tmp_path, cli):
    cli("solve", take_01_01, "--template", "cmu41", "-o", tmp_path / "cli.bvh")
    result = kinrepair.solve(kinrepair.read(take_01_01), template="cmu41")
    kinrepair.write_bvh(result, tmp_path / "py.bvh")
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    motion = kinrepair.read_motion(tmp_path / "py.bvh")
    # (The BVH gives every joint three rotation channels: more channels than the subject's skeleton.)
    assert motion["joints"] == result["joints"] and len(motion["channels"]) == len(result["channels"])


def test_gltf_is_the_cli_gltf(take_01_01, data_dir, tmp_path, cli):
    # A solve with its markers: the bytes `kinrepair solve --gltf` writes.
    cli("solve", take_01_01, "--template", "cmu41", "--gltf", tmp_path / "cli.glb")
    take = kinrepair.read(take_01_01)
    result = kinrepair.solve(take, template="cmu41")
    kinrepair.write_gltf(result, tmp_path / "py.glb", markers=take, name="01_01")
    assert (tmp_path / "py.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()
    # A motion file: the bytes of `kinrepair convert`, the BVH's unit guessed with a warning or given.
    bvh = data_dir / "takes" / "cmu-01_01" / "01_01.bvh"
    cli("convert", bvh, tmp_path / "conv.glb")
    with pytest.warns(UserWarning, match="taken as CMU ASF units"):
        kinrepair.write_gltf(kinrepair.read_motion(bvh), tmp_path / "conv-py.glb", name="01_01")
    assert (tmp_path / "conv-py.glb").read_bytes() == (tmp_path / "conv.glb").read_bytes()
    kinrepair.write_gltf(kinrepair.read_motion(bvh), tmp_path / "cm.glb", metres_per_unit=0.01)
    assert (tmp_path / "cm.glb").read_bytes() != (tmp_path / "conv.glb").read_bytes()
    with pytest.raises(kinrepair.Error, match="markers have 120 frames"):
        kinrepair.write_gltf(result, tmp_path / "bad.glb", markers=kinrepair.Take(np.zeros((120, 2, 3))))


def test_read_motion_amc(data_dir):
    d = data_dir / "takes" / "cmu-01_01"
    motion = kinrepair.read_motion(d / "01_01.amc", skeleton=d / "01.asf")
    assert motion["channels"].shape[1] == motion["skeleton"].num_channels == len(motion["channel_names"])
    assert motion["globals"].shape == (motion["channels"].shape[0], len(motion["joints"]), 4, 4)


def test_progress_callable_that_raises(take_01_01):
    def stop(done, total):
        raise KeyError("stop")

    with pytest.raises(KeyError):
        kinrepair.solve(kinrepair.read(take_01_01), template="cmu41", allow_missing=True, progress=stop)


def test_calibrate_is_the_cli_calibrate(take_01_01, tmp_path, cli):
    cli("calibrate", "--markers", take_01_01, "--template", "cmu41", "-o", tmp_path / "cli.json")
    take = kinrepair.read(take_01_01)
    subject, text = kinrepair.calibrate(take, template="cmu41")
    assert len(subject.markers) == 41 and 0 < subject.calibration_rms < 0.05 and text
    subject.save(tmp_path / "s.json")
    assert (tmp_path / "s.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    again = kinrepair.read_subject(tmp_path / "s.json")
    assert again.markers == subject.markers
    # A Subject object repairs as its file does.
    _, by_object = kinrepair.repair(take, subject=again, refill_passes=0)
    _, by_file = kinrepair.repair(take, subject=str(tmp_path / "s.json"), refill_passes=0)
    assert by_object["intervals"] == by_file["intervals"]


def test_corrupt_is_the_cli_corrupt_and_evaluate_scores_it(take_01_01, tmp_path, cli):
    cli("corrupt", take_01_01, "-o", tmp_path / "cli.c3d", "--truth", tmp_path / "truth.json", "--seed", 3)
    clean = kinrepair.read(take_01_01)
    broken = kinrepair.corrupt(clean, seed=3)
    kinrepair.write(broken, tmp_path / "py.c3d")
    assert (tmp_path / "py.c3d").read_bytes() == (tmp_path / "cli.c3d").read_bytes()
    assert broken.truth == json.loads((tmp_path / "truth.json").read_text())
    linear, _ = kinrepair.fill(broken, "linear")
    as_broken = kinrepair.evaluate(clean, broken, broken)["rows"][0]
    scored = kinrepair.evaluate(clean, broken, linear, method="linear")["rows"][0]
    assert scored["method"] == "linear" and scored["dpos_cm"] < as_broken["dpos_cm"]


def test_eval_methods_is_the_cli_eval(take_01_01, tmp_path, cli):
    cli("eval", "--clean", take_01_01, "--template", "cmu41", "--methods", "linear", "--seeds", "2",
        "--json", tmp_path / "cli.json")
    runs = []
    ours = kinrepair.eval_methods(kinrepair.read(take_01_01), template="cmu41", methods="linear", seeds=[2],
                                  progress=lambda done, total: runs.append((done, total)))
    theirs = json.loads((tmp_path / "cli.json").read_text())
    for report in (ours, theirs):  # times differ from run to run
        report.pop("seconds", None)
        report.pop("clean_solve_seconds")
        for row in report["rows"]:
            row.pop("seconds")
    assert ours == theirs
    assert runs == [(1, 1)]
